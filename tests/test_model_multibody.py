"""The free-floating exoskeleton + wearer model and its multibody ZMP (model/multibody.py)."""

import mujoco
import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from exowalk.analysis.claims import zmp_margin
from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model import describe, pinocchio_model
from exowalk.model.multibody import (
    multibody_zmp,
    pelvis_motion,
    walking_mjcf,
    walking_model,
    zmp_from_centroidal,
    zmp_from_states,
)
from exowalk.model.upper_body import hat_com_height_ref, hat_fraction, hat_inertial
from exowalk.model.urdf import mass_matrix
from exowalk.planning import plan_gait

# the paper's plan as its parameters say (no drive retiming; planning/drive_limits.py)
LITERAL = config_from_dict({"gait": {"enforce_drive_limits": False}})


@pytest.fixture(scope="module")
def cfg():
    return LITERAL  # the paper's plan, as in docs/interpretation.md


@pytest.fixture(scope="module")
def wm(cfg):
    return walking_model(cfg)


@pytest.fixture(scope="module")
def plan(cfg):
    return plan_gait(cfg)


def _g(wm):
    return float(-wm.model.gravity.linear[2])


def _rand_pose(rng, n):
    q = rng.uniform(-0.6, 0.9, (n, 6))
    pelvis = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.8, 1.0, n)])
    return pelvis, q


def test_hat_is_the_rest_of_de_leva():
    # head + trunk + 2 arms = 1 - 2 (thigh + shank + foot): the wearer weighs body.mass
    assert hat_fraction() == pytest.approx(1 - 2 * (0.1416 + 0.0433 + 0.0137), abs=1e-12)
    assert 0.30 < hat_com_height_ref() < 0.42  # between Winter's 0.32 m and the shoulders


def test_total_mass_is_description_plus_upper_body(cfg, wm):
    desc = describe(cfg)
    expected = sum(lk.inertial.mass for lk in desc.links) + hat_inertial(cfg).mass
    assert pin.computeTotalMass(wm.model) == pytest.approx(expected, rel=1e-14)
    assert wm.mass == pytest.approx(expected, rel=1e-14)
    # and, independently, from the config: wearer + exoskeleton
    exo = cfg.plant.exo
    legs = 2 * (exo.hip_bracket_mass + exo.upper_leg_mass + exo.lower_leg_mass + exo.foot_mass)
    assert expected == pytest.approx(cfg.body.mass + exo.pelvis_mass + legs, rel=1e-12)


def test_hat_height_override_moves_the_com(cfg):
    hi = config_from_dict({"body": {"hat_com_height": 0.5}})
    m0, m1 = walking_model(cfg), walking_model(hi)
    q0 = m0.config(np.zeros(3), np.zeros(6))
    c0 = pin.centerOfMass(m0.model, m0.model.createData(), q0)
    c1 = pin.centerOfMass(m1.model, m1.model.createData(), q0)
    dz = (0.5 - hat_inertial(cfg).com[2]) * hat_inertial(cfg).mass / m0.mass
    assert c1[2] - c0[2] == pytest.approx(dz, rel=1e-12)


def test_legs_are_the_description_s_legs(cfg, wm):
    """The joint block of the free-floating mass matrix is the fixed-base model's M(q)."""
    fixed = pinocchio_model(describe(cfg))
    rng = np.random.default_rng(3)
    data = wm.model.createData()
    for _ in range(10):
        q = rng.uniform(-1, 1, 6)
        M = pin.crba(wm.model, data, wm.config(rng.uniform(-1, 1, 3), q))
        M = np.triu(M) + np.triu(M, 1).T
        Mj = M[np.ix_(wm.v_index, wm.v_index)]
        Mf = mass_matrix(fixed, q)
        assert np.max(np.abs(Mj - Mf)) < 1e-10


def test_ankles_where_the_planner_put_them_and_stance_foot_still(wm, plan):
    sig, traj = plan.signals, plan.trajectory
    pelvis = np.column_stack([sig["pelvis_x"], sig["pelvis_y"], sig["pelvis_z"]])
    vel, _ = pelvis_motion(pelvis, traj.dt)
    data = wm.model.createData()
    still = 0
    for k in range(0, len(sig["t"]), 997):
        qp = wm.config(pelvis[k], traj.q[k])
        vp = wm.velocity(vel[k], traj.dq[k])
        pin.forwardKinematics(wm.model, data, qp, vp)
        pin.updateFramePlacements(wm.model, data)
        for side in ("l", "r"):
            fid = wm.frames[f"{side}_ankle"]
            planned = np.array([sig[f"{side}ankle_{a}"][k] for a in "xyz"])
            assert np.max(np.abs(data.oMf[fid].translation - planned)) < 1e-9
            on_ground = abs(planned[2] - plan.meta["geometry"]["ankle_height"]) < 1e-12
            v = pin.getFrameVelocity(wm.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            if on_ground and sig["support"][k] != 0:
                stance = "l" if sig["support"][k] > 0 else "r"
                if stance == side:
                    assert np.max(np.abs(v)) < 1e-5  # central differences of the pelvis, O(dt^2)
                    still += 1
    assert still > 10


def test_pelvis_acceleration_matches_the_lipm(plan):
    """The differenced pelvis (= LIPM COM) obeys eq. 5 in stretched time: x'' = (w/k)^2 (x - p)."""
    sig = plan.signals
    pos = np.column_stack([sig["pelvis_x"], sig["pelvis_y"], sig["pelvis_z"]])
    _, acc = pelvis_motion(pos, plan.trajectory.dt)
    w2 = (plan.omega / plan.meta["stretch"]) ** 2
    lipm = w2 * (plan.xy("com") - plan.xy("zmp"))
    err = np.abs(acc[2:-2, :2] - lipm[2:-2])
    assert err.max() < 1e-4


def test_static_pose_zmp_is_com_projection(wm):
    rng = np.random.default_rng(0)
    pelvis, q = _rand_pose(rng, 40)
    z = np.zeros((40, 3))
    r = zmp_from_states(wm, pelvis, z, z, q, np.zeros((40, 6)), np.zeros((40, 6)))
    assert np.max(np.abs(r["zmp_mb_x"] - r["com_mb_x"])) < 1e-9
    assert np.max(np.abs(r["zmp_mb_y"] - r["com_mb_y"])) < 1e-9
    assert np.allclose(r["force_z"], wm.mass * _g(wm), rtol=1e-12)


def test_translating_rigid_body_is_the_cart_table(wm):
    """Legs locked, pelvis accelerating horizontally by a: p = c - c_z a / g (k_G = 0)."""
    rng = np.random.default_rng(1)
    n = 30
    pelvis, q = _rand_pose(rng, n)
    a = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), np.zeros(n)])
    v = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), np.zeros(n)])
    r = zmp_from_states(wm, pelvis, v, a, q, np.zeros((n, 6)), np.zeros((n, 6)))
    g = _g(wm)
    assert np.max(np.abs(r["zmp_mb_x"] - (r["com_mb_x"] - r["com_mb_z"] * a[:, 0] / g))) < 1e-9
    assert np.max(np.abs(r["zmp_mb_y"] - (r["com_mb_y"] - r["com_mb_z"] * a[:, 1] / g))) < 1e-9
    assert np.max(np.abs(np.column_stack([r[f"torque_com_{c}"] for c in "xyz"]))) < 1e-9


def _root_wrench_zmp(pos, R, F_world, T_world, z0=0.0):
    """ZMP from the external wrench (F, T about the root origin ``pos``), world axes."""
    dz = pos[2] - z0
    px = pos[0] - (T_world[1] + dz * F_world[0]) / F_world[2]
    py = pos[1] - (dz * F_world[1] - T_world[0]) / F_world[2]
    return np.array([px, py])


def _random_motion(rng):
    tilt = pin.Quaternion(pin.exp3(rng.uniform(-0.25, 0.25, 3)))  # up to ~25 deg
    return dict(
        pos=np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.8, 1.0)]),
        quat=tilt,
        vlin=rng.uniform(-1, 1, 3), acc=rng.uniform(-2, 2, 3) * np.array([1, 1, 0.3]),
        w=rng.uniform(-1, 1, 3), dw=rng.uniform(-2, 2, 3),
        q=rng.uniform(-0.6, 0.9, 6), dq=rng.uniform(-3, 3, 6), ddq=rng.uniform(-20, 20, 6),
    )


def _pin_state(wm, s):
    R = s["quat"].toRotationMatrix()
    qp = np.zeros(wm.model.nq)
    qp[:3] = s["pos"]
    qp[3:7] = s["quat"].coeffs()  # x, y, z, w
    qp[wm.q_index] = s["q"]
    v_loc = R.T @ s["vlin"]
    vp = np.zeros(wm.model.nv)
    vp[:3], vp[3:6] = v_loc, s["w"]
    vp[wm.v_index] = s["dq"]
    ap = np.zeros(wm.model.nv)
    ap[:3] = R.T @ s["acc"] - np.cross(s["w"], v_loc)  # spatial from classical acceleration
    ap[3:6] = s["dw"]
    ap[wm.v_index] = s["ddq"]
    return qp, vp, ap, R


def test_zmp_formula_against_mujoco_and_rnea(cfg, wm):
    """Random motions (tilted, rotating root): the centroidal ZMP equals the ZMP of the root
    wrench from MuJoCo's mj_inverse on the same model written as MJCF with a free joint, and
    from Pinocchio's RNEA."""
    mj = mujoco.MjModel.from_xml_string(walking_mjcf(cfg))
    mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_DAMPER
    md = mujoco.MjData(mj)
    jq = [mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in JOINTS]
    jv = [mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in JOINTS]
    assert mj.nv == 12 and mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    data = wm.model.createData()
    rng = np.random.default_rng(7)
    for _ in range(30):
        s = _random_motion(rng)
        qp, vp, ap, R = _pin_state(wm, s)
        h = pin.computeCentroidalMomentumTimeVariation(wm.model, data, qp, vp, ap)
        r = zmp_from_centroidal(data.com[0][None, :].copy(), np.concatenate([h.linear, h.angular])[None, :],
                                wm.mass, _g(wm))
        p_cent = np.array([r["zmp_mb_x"][0], r["zmp_mb_y"][0]])
        # MuJoCo: qpos quat (w, x, y, z); free-joint velocity: linear world, angular local
        md.qpos[:3] = s["pos"]
        c = s["quat"].coeffs()
        md.qpos[3:7] = [c[3], c[0], c[1], c[2]]
        md.qpos[jq] = s["q"]
        md.qvel[:3], md.qvel[3:6] = s["vlin"], s["w"]
        md.qvel[jv] = s["dq"]
        md.qacc[:3], md.qacc[3:6] = s["acc"], s["dw"]
        md.qacc[jv] = s["ddq"]
        mujoco.mj_inverse(mj, md)
        F, T = md.qfrc_inverse[:3].copy(), R @ md.qfrc_inverse[3:6]
        p_mj = _root_wrench_zmp(s["pos"], R, F, T)
        # Pinocchio RNEA: the root's generalised force is the wrench in the root frame
        tau = pin.rnea(wm.model, wm.model.createData(), qp, vp, ap)
        p_rnea = _root_wrench_zmp(s["pos"], R, R @ tau[:3], R @ tau[3:6])
        assert np.max(np.abs(p_cent - p_mj)) < 1e-9
        assert np.max(np.abs(p_cent - p_rnea)) < 1e-9
        assert abs(r["com_mb_z"][0] - md.subtree_com[mj.body("pelvis").id][2]) < 1e-12


def test_default_plan_margins(cfg, plan, wm):
    """Report the LIPM and multibody margins of the default plan (measured, not asserted:
    docs/interpretation.md, Section III-A, 'Multibody ZMP check')."""
    r = multibody_zmp(cfg, plan, every=0.01, wm=wm)
    assert len(r["t"]) == 5001 and r["t"][1] == pytest.approx(0.01)
    for k, v in r.items():
        assert np.all(np.isfinite(v)), k
    assert np.all(r["force_z"] > 0)
    lipm = zmp_margin(pd.DataFrame({"t": plan.t, "zmp_x": plan.signals["zmp_x"], "zmp_y": plan.signals["zmp_y"]}),
                      plan.meta)
    mb = zmp_margin(pd.DataFrame({"t": r["t"], "zmp_x": r["zmp_mb_x"], "zmp_y": r["zmp_mb_y"]}), plan.meta)
    dist = np.hypot(r["zmp_mb_x"] - r["zmp_lipm_x"], r["zmp_mb_y"] - r["zmp_lipm_y"])
    print(f"\nLIPM ZMP margin {lipm * 1e3:.1f} mm, multibody ZMP margin {mb * 1e3:.1f} mm, "
          f"max |ZMP_mb - ZMP_LIPM| {dist.max() * 1e3:.1f} mm at t = {r['t'][dist.argmax()]:.2f} s")
    assert np.isfinite(lipm) and np.isfinite(mb)
    # the LIPM ZMP of the plan is the planner's guarantee (tested in test_planning_*)
    assert lipm > 0


def test_bad_every(cfg, plan, wm):
    with pytest.raises(ExowalkError, match="zmp-every"):
        multibody_zmp(cfg, plan, every=0.0, wm=wm)


def test_files_figures_and_margins(cfg, plan, tmp_path):
    """plan_mbzmp.csv holds what multibody_zmp returns; zmp_margins from the files equals the
    per-sample margins computed here; zmp_sections draws its two figures."""
    from exowalk.analysis.figures_zmp import support_margin, zmp_margins, zmp_sections
    from exowalk.model.multibody import write_plan_mbzmp
    from exowalk.planning import write_plan

    write_plan(plan, tmp_path)
    res = write_plan_mbzmp(cfg, plan, tmp_path, every=0.02)
    df = pd.read_csv(tmp_path / "plan_mbzmp.csv")
    assert {"t", "zmp_mb_x", "zmp_mb_y", "com_mb_x", "com_mb_y", "com_mb_z"} <= set(df.columns)
    assert np.allclose(df["zmp_mb_x"], res["zmp_mb_x"], atol=1e-9, rtol=1e-8)
    nums = zmp_margins(pd.read_csv(tmp_path / "plan.csv"), df, plan.meta)
    m = support_margin(res["t"], np.column_stack([res["zmp_mb_x"], res["zmp_mb_y"]]), plan.meta)
    assert nums["mb_margin_m"] == pytest.approx(np.nanmin(m), abs=1e-8)
    assert nums["mb_outside_s"] == pytest.approx(0.02 * np.sum(m < 0))
    assert nums["sample_s"] == pytest.approx(0.02)
    secs = zmp_sections(tmp_path)
    assert len(secs) == 1 and len(secs[0].figures) == 2
    for f in secs[0].figures:
        assert (tmp_path / f.path).stat().st_size > 10_000


def test_support_margin_is_signed_distance():
    meta = {"geometry": {"foot_length": 0.2, "foot_width": 0.1}, "initial_feet": {"left": [0.0, 0.1],
            "right": [0.0, -0.1]}, "footsteps": []}
    t = np.zeros(4)
    xy = np.array([[0.0, 0.0], [0.0, 0.15], [0.0, 0.16], [0.13, 0.0]])
    from exowalk.analysis.figures_zmp import support_margin

    assert np.allclose(support_margin(t, xy, meta), [0.1, 0.0, -0.01, -0.03])


def test_cli_plan_prints_both_margins(tmp_path, capsys):
    from exowalk.cli import main

    with pytest.raises(SystemExit) as e:
        main(["plan", "--no-figures", "--zmp-every", "0.05", "--out", str(tmp_path)])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "LIPM" in out and "multibody" in out
    assert len(pd.read_csv(tmp_path / "plan_mbzmp.csv")) == 1001
    with pytest.raises(SystemExit) as e:
        main(["plan", "--no-figures", "--no-zmp-check", "--out", str(tmp_path / "b")])
    assert e.value.code == 0 and not (tmp_path / "b" / "plan_mbzmp.csv").exists()
    with pytest.raises(SystemExit) as e:
        main(["plan", "--no-figures", "--zmp-every", "0", "--out", str(tmp_path / "c")])
    assert e.value.code == 2 and "--zmp-every" in capsys.readouterr().err


def test_cli_plan_skips_the_check_for_a_user_model(tmp_path, capsys):
    from exowalk.cli import main
    from exowalk.model import to_urdf

    (tmp_path / "u.urdf").write_text(to_urdf(describe(ExowalkConfig())))
    joints = "\n".join(f'{j} = "{j}"' for j in JOINTS)
    (tmp_path / "u.toml").write_text(f'[plant.user_model]\npath = "{tmp_path / "u.urdf"}"\n'
                                     f"[plant.user_model.joints]\n{joints}\n")
    with pytest.raises(SystemExit) as e:
        main(["plan", "--no-figures", "--config", str(tmp_path / "u.toml"), "--out", str(tmp_path / "o")])
    assert e.value.code == 0 and "skipped" in capsys.readouterr().out
    assert not (tmp_path / "o" / "plan_mbzmp.csv").exists()
