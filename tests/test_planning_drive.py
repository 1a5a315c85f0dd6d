"""The drive check and the retiming (planning/drive_limits.py): a retimed plan's peak speeds are
within the drive's, the literal plan is kept on request, an infeasible plan is one ExowalkError
naming the joint, the time and the limit; the ground torque check by RNEA agrees with statics."""

import math
import subprocess
import sys

import numpy as np
import pytest

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model.drive import drive_params
from exowalk.planning import plan_gait
from exowalk.planning.drive_limits import speed_peaks, stance_torques, walking_model_for

VLIM = drive_params(ExowalkConfig().plant.drive).speed_limit  # 5000 r/min / 160 = 3.27 rad/s


@pytest.fixture(scope="module")
def default():
    return plan_gait(ExowalkConfig())


@pytest.fixture(scope="module")
def literal():
    return plan_gait(config_from_dict({"gait": {"enforce_drive_limits": False}}))


def test_speed_limit_is_the_drives():
    assert VLIM == pytest.approx(2 * math.pi * 5000 / 60 / 160)


def test_default_plan_is_retimed_within_the_drive(default, literal):
    # the paper's literal plan asks the knee for 3.67 rad/s in the initial step
    lim = literal.meta["drive_limits"]
    assert not lim["speed_feasible"] and any(v.startswith("rkp") for v in lim["speed_violations"])
    assert np.abs(literal.trajectory.dq).max() == pytest.approx(3.67, abs=0.01)
    # retimed: every sample within the drive's speed; only the initial step changed
    assert np.abs(default.trajectory.dq).max() <= VLIM
    notes = default.meta["drive_limits"]["retimed"]
    assert [n["parameter"] for n in notes] == ["gait.initial_step.T_S"]
    assert default.period == literal.period == pytest.approx(5.2)
    T0 = notes[0]["to"]
    assert default.periodic_start == pytest.approx(2.0 * (1.0 + T0))
    # minimal: one dt (stretched) less and the start is too fast again
    shorter = config_from_dict({"gait": {"enforce_drive_limits": False, "initial_step": {
        "T_S": T0 - 0.0005, "L_S": 0.33, "t_X": (T0 - 0.0005) / 1.4, "t_Z": (T0 - 0.0005) / 1.5}}})
    assert np.abs(plan_gait(shorter).trajectory.dq).max() > VLIM
    # the repeated cycle is the literal one, sample for sample
    s0, s1 = (int(round(p.periodic_start / p.trajectory.dt)) for p in (default, literal))
    n = int(round(default.period / default.trajectory.dt))
    assert np.allclose(default.trajectory.q[s0:s0 + n], literal.trajectory.q[s1:s1 + n], atol=1e-9)


def test_too_fast_cycle_stretches_the_walk_minimally():
    cfg = config_from_dict({"gait": {"stretch": 1.2, "duration": 40.0}})
    p = plan_gait(cfg)
    notes = p.meta["drive_limits"]["retimed"]
    assert notes[0]["parameter"] == "gait.stretch"
    k = notes[0]["to"]
    v, _ = speed_peaks(p, p.periodic_start)
    assert v.max() <= VLIM and p.period == pytest.approx(2 * 1.3 * k)
    # speeds scale as 1/k: k_min = k peak / limit is the smallest feasible stretch; the chosen
    # one is at most 50 dt of period above it (the search for a start of whole dt, to tile)
    k_min = k * v.max() / VLIM
    assert 0.0 <= k - k_min <= 50 * 0.001 / 2.6
    assert abs(p.period / 0.001 - round(p.period / 0.001)) < 1e-6
    assert np.abs(p.trajectory.dq).max() <= VLIM


def test_infeasible_plan_names_joint_time_and_limit():
    cfg = config_from_dict({"plant": {"drive": {"max_motor_speed_rpm": 1000.0}}})
    with pytest.raises(ExowalkError) as e:
        plan_gait(cfg)
    msg = str(e.value)
    assert any(j in msg for j in JOINTS)
    assert "rad/s at t = " in msg and "0.65 rad/s" in msg  # 1000 r/min / 160


def test_cli_infeasible_is_one_line_exit_2(tmp_path):
    c = tmp_path / "c.toml"
    c.write_text("[plant.drive]\nmax_motor_speed_rpm = 1000.0\n")
    r = subprocess.run([sys.executable, "-m", "exowalk", "plan", "--no-figures", "--no-zmp-check",
                        "--config", str(c), "--out", str(tmp_path / "p")], capture_output=True, text=True)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_literal_plan_is_kept_and_warned(tmp_path):
    c = tmp_path / "c.toml"
    c.write_text("[gait]\nenforce_drive_limits = false\n")
    r = subprocess.run([sys.executable, "-m", "exowalk", "plan", "--no-figures", "--no-zmp-check",
                        "--config", str(c), "--out", str(tmp_path / "p")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "warning: rkp needs 3.67 rad/s" in r.stderr


def test_stance_torques_are_the_statics_of_the_stance_foot():
    """Quasi-static single support: the RNEA with the ground wrench on the stance foot equals
    G(q) - J_foot^T f with f the weight at the COM, by Pinocchio's Jacobian (another path)."""
    import pinocchio as pin

    cfg = ExowalkConfig()
    wm = walking_model_for(cfg)
    model, data = wm.model, wm.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q6 = rng.uniform([-0.3, 0.0, -0.3, 0.0, -0.1, -0.1], [0.3, 0.6, 0.3, 0.6, 0.1, 0.1])
        pelvis = np.array([0.01, 0.02, 0.9])
        z = np.zeros((1, 6))
        m = {"pelvis": pelvis[None], "pelvis_vel": np.zeros((1, 3)), "pelvis_acc": np.zeros((1, 3)),
             "q": q6[None], "dq": z, "ddq": z, "support": np.array([1])}
        tau = stance_torques(wm, m, np.zeros((1, 2)), np.zeros((1, 2, 2)))[0]
        q = wm.config(pelvis, q6)
        G = pin.computeGeneralizedGravity(model, data, q)
        c = pin.centerOfMass(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        fid = wm.frames["l_ankle"]
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        # the weight acts at the COM; carried to the ankle point it adds a moment
        a = data.oMf[fid].translation
        F = np.array([0.0, 0.0, wm.mass * 9.81])
        wrench = np.concatenate([F, np.cross(c - a, F)])
        want = G - J.T @ wrench
        assert np.abs(want[:6]).max() < 1e-8  # the root is balanced
        assert np.allclose(tau, want[wm.v_index], atol=1e-8)


def test_weight_support_share_lowers_the_stance_torque():
    base = {"plant": {"condition": "ground"}}
    p0 = plan_gait(config_from_dict(base))
    p5 = plan_gait(config_from_dict({"plant": {"condition": "ground",
                                               "ground": {"crutch": {"weight_support": 0.5}}}}))
    t0, t5 = p0.meta["drive_limits"]["peak_torque"], p5.meta["drive_limits"]["peak_torque"]
    assert p5.meta["drive_limits"]["torque_weight_support"] == 0.5
    for j in ("lhr", "rhr", "lkp", "rkp"):
        assert t5[j]["peak_nm"] < t0[j]["peak_nm"]


def test_plan_key_sees_the_drive_not_the_seed():
    from exowalk.planning.drive_limits import plan_key

    base = plan_key(ExowalkConfig())
    assert plan_key(config_from_dict({"plant": {"seed": 7}})) == base
    assert plan_key(config_from_dict({"plant": {"drive": {"max_motor_speed_rpm": 4000.0}}})) != base
    assert plan_key(config_from_dict({"plant": {"condition": "ground"}})) != base


def test_double_support_splits_the_weight_by_the_zmp_between_the_feet():
    """Standing on parallel legs with the COM off the middle: each leg carries the share of the
    weight given by where the COM (the static ZMP) lies between the foot centres."""
    import pinocchio as pin

    cfg = ExowalkConfig()
    wm = walking_model_for(cfg)
    model, data = wm.model, wm.model.createData()
    q6 = np.array([0.1, 0.2, 0.1, 0.2, 0.0, 0.0])
    for dy in (0.0, 0.03, -0.05):
        pelvis = np.array([0.0, dy, 0.9])
        q = wm.config(pelvis, q6)
        pin.framesForwardKinematics(model, data, q)
        feet = np.array([[data.oMf[wm.frames[f]].translation[:2] for f in ("l_ankle", "r_ankle")]])
        z = np.zeros((1, 6))
        m = {"pelvis": pelvis[None], "pelvis_vel": np.zeros((1, 3)), "pelvis_acc": np.zeros((1, 3)),
             "q": q6[None], "dq": z, "ddq": z, "support": np.array([0])}
        tau = stance_torques(wm, m, np.zeros((1, 2)), feet)[0]
        c = pin.centerOfMass(model, data, q)[:2]
        cl, cr = feet[0]
        s = float((c - cr) @ (cl - cr) / ((cl - cr) @ (cl - cr)))
        G = pin.computeGeneralizedGravity(model, data, q)[wm.v_index]
        kl, kr = JOINTS.index("lkp"), JOINTS.index("rkp")
        assert (tau[kl] - G[kl]) * (1.0 - s) == pytest.approx((tau[kr] - G[kr]) * s, rel=1e-9, abs=1e-9)
        if dy == 0.0:
            assert tau[kl] == pytest.approx(tau[kr], rel=1e-9)


@pytest.mark.parametrize("share", [0.0, 0.3, 0.6])
def test_static_hip_roll_is_the_planners_inverse_dynamics_of_quiet_single_support(share):
    """The closed form (the gravity moment of everything above the stance hip roll joint) equals
    the RNEA with the ground wrench on the stance foot, at the zero posture, for either stance leg
    and a constant support share; and for equal legs it is g M d (d half the hip spacing)."""
    from exowalk.planning.drive_limits import static_hip_roll

    cfg = ExowalkConfig()
    wm = walking_model_for(cfg)
    z = np.zeros((1, 6))
    d = 0.5 * cfg.body.hip_spacing
    for side, support, col in (("l", 1, JOINTS.index("lhr")), ("r", -1, JOINTS.index("rhr"))):
        m = {"pelvis": np.array([[0.0, 0.0, 0.95]]), "pelvis_vel": np.zeros((1, 3)), "pelvis_acc": np.zeros((1, 3)),
             "q": z, "dq": z, "ddq": z, "support": np.array([support])}
        tau = stance_torques(wm, m, np.zeros((1, 2)), np.zeros((1, 2, 2)), support_share=share)[0]
        bound = static_hip_roll(wm, 61.7, share, side)
        assert abs(tau[col]) == pytest.approx(bound["with_support_nm"], rel=1e-9, abs=1e-9)
        assert bound["torque_nm"] == pytest.approx(9.81 * wm.mass * d, rel=1e-12)
        assert bound["with_support_nm"] == pytest.approx((1.0 - share) * bound["torque_nm"], rel=1e-12)
    # the least share that fits the drive: exactly at the limit there
    b = static_hip_roll(wm, 61.7)
    assert static_hip_roll(wm, 61.7, b["share_needed"])["with_support_nm"] == pytest.approx(61.7, rel=1e-12)
