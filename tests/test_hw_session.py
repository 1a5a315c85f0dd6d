"""The session on the runtime: a stop at any moment ends standing, a start from any pose inside
the limits reaches the plan's first pose, a pose outside them is refused (exit 2, the joint named).

The closed-loop runs use the MuJoCo plant (``sim`` backend) under PD on a virtual clock: the
loop's own code, faster than real time, with no timing on a shared machine to disturb it."""

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig
from exowalk.control.pd import PDController
from exowalk.errors import ExowalkError
from exowalk.hardware.backends import open_backend
from exowalk.hardware.log import read_log
from exowalk.hardware.loop import RealtimeLoop
from exowalk.hardware.realtime import VirtualClock
from exowalk.hardware.session import Session
from exowalk.joints import JOINTS, columns
from exowalk.planning import ik, plan_gait
from exowalk.planning.stopping import StopTable

SPEED_STANDING = 0.05  # [rad/s] every joint slower than this: standing
FOOT_TOL = 0.025  # [m] each ankle this close to its foothold (relative to the hips); PD under gravity
# holds the hips ~1 deg low: about 1 cm at the ankle, well inside a foot (0.275 x 0.125 m)


@pytest.fixture(scope="module")
def planned():
    cfg = ExowalkConfig()
    plan = plan_gait(cfg)
    return cfg, plan, StopTable(plan, cfg, plan.trajectory)


def _ankles(cfg, q):
    """Both ankles relative to their hip joints (left, right) for joint angles ``q``."""
    b = cfg.body
    i = {j: JOINTS.index(j) for j in JOINTS}
    left = ik.leg_fk(q[i["lhr"]], q[i["lhp"]], q[i["lkp"]], 1, b.thigh_length, b.shank_length)
    right = ik.leg_fk(q[i["rhr"]], q[i["rhp"]], q[i["rkp"]], -1, b.thigh_length, b.shank_length)
    return np.array(left), np.array(right)


# -- the stopping steps, planned -----------------------------------------------------------------
def test_each_stopping_step_continues_the_walk_and_ends_in_the_standing_pose(planned):
    cfg, plan, table = planned
    traj, g = plan.trajectory, cfg.gait
    k, a = g.stretch, 0.5 * cfg.body.hip_spacing
    assert not table.rejected
    for stop in table.step_stops + table.shift_stops:
        tr = stop.trajectory
        q, dq, ddq = traj.sample(stop.t_switch)
        np.testing.assert_allclose(tr.q[0], q, atol=1e-6)  # angles, rates, accelerations continue
        np.testing.assert_allclose(tr.dq[0], dq, atol=1e-5)
        # (the walk's own ankle acceleration jumps at the touch-down that ends the swing, which
        # is where a step's stop switches in: compare one sample after it)
        np.testing.assert_allclose(tr.ddq[1], traj.sample(stop.t_switch + tr.dt)[2], atol=1e-3)
        np.testing.assert_allclose(tr.q[-1], traj.q[0], atol=1e-9)  # the plan's own standing pose
        assert np.all(tr.dq[-1] == 0.0) and np.all(tr.ddq[-1] == 0.0)
        # the rates are those of the angles (central differences on the grid; their error is at
        # most dt |ddq| / 2 where the acceleration jumps, at lift-off and touch-down)
        fd = (tr.q[2:] - tr.q[:-2]) / (2 * tr.dt)
        assert np.abs(fd - tr.dq[1:-1]).max() <= 0.5 * tr.dt * np.abs(tr.ddq).max() + 1e-9
        s, m = stop.signals, stop.signals["middle"]
        np.testing.assert_allclose(s["dcm"][-1], m, atol=1e-9)  # capture point in the middle ...
        np.testing.assert_allclose(s["com"][-1], m, atol=1e-9)  # ... and the COM on it: at rest
        np.testing.assert_allclose(stop.feet, [[m[0], a], [m[0], -a]], atol=1e-12)  # side by side
        shift = s["t"] >= s["t"][-1] - k * g.weight_shift
        zmp = s["zmp"][shift]
        assert np.all(np.abs(zmp[:, 0] - m[0]) <= 0.5 * cfg.body.foot_length + 1e-9)
        assert np.all(np.abs(zmp[:, 1]) <= a + 0.5 * cfg.body.foot_width + 1e-9)
        # standing within one step plus 2 s of the end of the current step
        assert stop.t_standing <= k * g.step.T_S + 2.0 + 1e-9


@settings(max_examples=60, deadline=None)
@given(t=st.floats(0.0, 300.0))
def test_a_request_at_any_time_gets_a_stop_that_starts_on_the_walk(planned, t):
    """The switch comes after the request, within one step, and the (periodically mapped)
    stopping step's first sample is the walk's at the switch."""
    cfg, plan, table = planned
    ts, stop = table.select(t)
    k = cfg.gait.stretch
    assert stop is not None
    assert t <= ts <= t + k * cfg.gait.step.T_S + 1e-9
    q, dq, _ = plan.trajectory.sample(ts)
    np.testing.assert_allclose(stop.trajectory.q[0], q, atol=1e-6)
    np.testing.assert_allclose(stop.trajectory.dq[0], dq, atol=1e-5)


# -- the start -----------------------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(j=st.integers(0, 5), side=st.sampled_from([-1, 1]), by=st.floats(1e-6, 1.0))
def test_a_start_pose_outside_the_limits_is_refused_naming_the_joint(j, side, by):
    hw = ExowalkConfig().hardware
    traj = _planned_trajectory()
    ses = Session(hw, traj)
    q = traj.q[0].copy()
    q[j] = (hw.safety.q_max[j] + by) if side > 0 else (hw.safety.q_min[j] - by)
    with pytest.raises(ExowalkError) as err:
        ses.check_start(q)
    assert JOINTS[j] in err.value.field
    ses.check_start(np.clip(q, hw.safety.q_min, hw.safety.q_max))  # on the limit: accepted


_TRAJ = []


def _planned_trajectory():
    if not _TRAJ:
        _TRAJ.append(plan_gait(ExowalkConfig()).trajectory)
    return _TRAJ[0]


def test_run_refuses_a_start_pose_outside_the_limits_exit_2(tmp_path):
    cfgf = tmp_path / "c.toml"  # the mock starts with straight legs: knee 0 < q_min 10 deg
    cfgf.write_text("[hardware.safety]\nq_min = [-0.36, 0.1745, -0.36, -0.087, -0.32, -0.32]\n")
    r = subprocess.run([sys.executable, "-m", "exowalk", "run", "--backend", "mock", "--no-realtime",
                        "--no-estop-key", "--config", str(cfgf), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "lkp" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o" / "timing.json").exists()


# -- closed loop on the MuJoCo plant, virtual clock ------------------------------------------------
def _session_cfg():
    cfg = ExowalkConfig()
    hw = cfg.hardware
    hw.realtime = False
    hw.hold_time = 5.0  # the default: PD brings the legs to rest 1-3 s after the reference stands
    hw.stop_fade = 0.1
    # the plant's disturbance is the walking wearer's push in the gait's rhythm (eq. 14's D(t)):
    # off here, where the wearer stands still (with it PD keeps the legs moving at 0.05-0.25 rad/s)
    cfg.plant.disturbance.enabled = False
    return cfg


def _closed_loop(tmp_path, cfg, q0, stop_at=None, duration=None):
    plan = plan_gait(cfg)
    traj = plan.trajectory
    stops = StopTable(plan, cfg, traj)
    bus = open_backend("sim", cfg, q0=q0)
    K = None if stop_at is None else int(round(stop_at / cfg.hardware.period))

    def hook(loop, k):
        if k == K:
            loop.request_stop("test")

    try:
        res = RealtimeLoop(cfg.hardware, bus, PDController(cfg.control.pd), traj, tmp_path, duration=duration,
                           install_signals=False, hook=hook, stops=stops, clock=VirtualClock()).run()
    finally:
        bus.close()
    return res, read_log(tmp_path / "log.csv"), traj


def _draw(seed_note: str) -> np.random.Generator:
    """A random generator seeded from the note (the same draw on every run: CI is reproducible;
    set EXOWALK_TEST_ENTROPY=1 to draw afresh and explore)."""
    import os
    import zlib

    seed = (int(np.random.SeedSequence().entropy % 2**32) if os.environ.get("EXOWALK_TEST_ENTROPY")
            else zlib.crc32(seed_note.encode()))
    print(f"{seed_note}: seed {seed}")
    return np.random.default_rng(seed)


@pytest.mark.slow
@pytest.mark.parametrize("window", [(0.0, 2.0), (2.0, 4.0), (4.0, 16.0)], ids=["ramp", "weight shift", "walk"])
def test_a_stop_at_any_moment_ends_standing(tmp_path, window):
    """A stop requested at a random time of the ramp, the weight shift or the walk."""
    cfg = _session_cfg()
    stop_at = float(_draw(f"stop in {window}").uniform(*window))
    res, d, traj = _closed_loop(tmp_path, cfg, np.zeros(6), stop_at=stop_at)
    stop = res.timing["stop"]
    print(f"stop at {stop_at:.3f} s: {json.dumps(stop)}")
    assert res.safety == "ok" and res.trip == "none", res.timing["events"]
    assert (d.safety == "ok").all()
    assert list(dict.fromkeys(d.phase))[-3:] == ["standing", "fade", "done"]
    stand = d[d.phase == "standing"]
    last = stand.iloc[-1]
    assert np.abs(last[columns("dq")].to_numpy(float)).max() < SPEED_STANDING
    # both feet on their footholds: the measured pose puts each ankle where the standing pose does
    got = _ankles(cfg, last[columns("q")].to_numpy(float))
    want = _ankles(cfg, traj.q[0])
    for g_, w_ in zip(got, want):
        assert np.linalg.norm(g_ - w_) < FOOT_TOL
    if "switch_t" in stop:  # walking: the reference stands within one step + 2 s of the step's end
        assert stop["standing_t"] - stop["switch_t"] <= cfg.gait.stretch * cfg.gait.step.T_S + 2.0
        assert stop["planner"] == "dcm"
    assert stop["fade_t"] - stop["standing_t"] == pytest.approx(cfg.hardware.hold_time, abs=1.5e-3)
    rest = np.abs(stand[columns("dq")].to_numpy()).max(axis=1) >= SPEED_STANDING
    t_rest = stand.t.to_numpy()[np.nonzero(rest)[0][-1] + 1] if rest.any() else stand.t.iloc[0]
    print(f"  the legs at rest {t_rest - stop['standing_t']:.2f} s after the reference stands")


START_MARGIN = np.radians(2.0)  # PD lets a leg sag ~1 deg under gravity before its torque builds up
START_SEEDS = (20261215, 7)  # seeded: CI sees the same poses on every run


def _holdable_pose(cfg, seed: int) -> np.ndarray:
    """A random pose inside the limits that the start's controller (PD) can hold: its static sag
    under gravity, |G_i(q)| / K_cp,i (the model's G, Pinocchio), at most half the tracking limit.
    PD alone has no gravity feed-forward; from a hip bent 90 deg the leg's weight (~60 N m) is
    the drive's whole limit, and a knee at 60 deg sags 17 of the 20 deg PD may lose: such poses
    trip tracking_error whatever the start does, so they are not what this test is about."""
    from exowalk.model import describe, pinocchio_model
    from exowalk.model.urdf import gravity

    s = cfg.hardware.safety
    pm = pinocchio_model(describe(cfg))
    kp = np.array(cfg.control.pd.K_cp)
    lo, hi = np.array(s.q_min) + START_MARGIN, np.array(s.q_max) - START_MARGIN
    rng = np.random.default_rng(seed)
    for _ in range(10000):
        q0 = rng.uniform(lo, hi)
        if np.all(np.abs(gravity(pm, q0)) / kp <= 0.5 * np.asarray(s.tracking_error_limit)):
            return q0
    raise AssertionError("no holdable pose drawn")


@pytest.mark.slow
@pytest.mark.parametrize("n", range(2))
def test_a_start_from_any_pose_inside_the_limits_reaches_the_first_pose(tmp_path, n):
    cfg = _session_cfg()
    s = cfg.hardware.safety
    q0 = _holdable_pose(cfg, START_SEEDS[n])
    print("start pose [deg]:", np.degrees(q0).round(1))
    traj = _planned_trajectory()
    ramp = Session(cfg.hardware, traj)
    ramp.start(q0)
    res, d, _ = _closed_loop(tmp_path, cfg, q0, stop_at=ramp.ramp_time)  # stop as the ramp ends
    assert res.safety == "ok" and res.trip == "none", res.timing["events"]  # no velocity trip
    assert res.timing["start_ramp_s"] == pytest.approx(ramp.ramp_time)
    assert np.all(np.abs(d[columns("dq")].to_numpy()) <= np.array(s.velocity_limit))
    ref = d[d.phase == "ramp"][columns("dqd")].to_numpy()
    assert np.all(np.abs(ref) <= cfg.hardware.start_speed * np.array(s.velocity_limit) + 1e-9)
    end = d[d.phase == "standing"].iloc[-1]
    assert np.abs(end[columns("q")].to_numpy(float) - traj.q[0]).max() < 0.05  # PD's offset under gravity
