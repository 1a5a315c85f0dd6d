"""The safety supervisor: each trip fires on its own fault and not otherwise, and the torque of
the cycle that detects it is already the safe state's."""

import math

import numpy as np
import pytest

from exowalk.config import ExowalkConfig
from exowalk.config.hardware import HardwareConfig
from exowalk.control.pd import PDController
from exowalk.hardware.bus import JointState, MockBus
from exowalk.hardware.supervisor import UNTRUSTED, SafetyState, Supervisor, Trip, stale_limit
from exowalk.joints import INDEX, N_JOINTS
from exowalk.planning.trajectory import Reference
from synthetic import synthetic_trajectory
from test_hw_supervisor_kernel import ReferenceSupervisor

P = 0.001
IMPL = [Supervisor]


@pytest.fixture(autouse=True, params=[Supervisor, ReferenceSupervisor], ids=["kernel", "reference"])
def implementation(request):
    """Every test runs against the numba kernels and against the tests' NumPy reference."""
    IMPL[0] = request.param
    yield


class Feeder:
    """A smooth, legal motion fed straight into the supervisor, one cycle per ``step``."""

    def __init__(self, cfg: HardwareConfig | None = None):
        self.cfg = cfg or HardwareConfig()
        self.sup = IMPL[0](self.cfg)
        self.sup.armed = True
        self.meas = JointState()
        self.meas.enabled[:] = True
        self.ref = Reference()
        self.tau_cmd = np.full(N_JOINTS, 5.0)
        self.k = 0

    def nominal(self, k: int) -> None:
        t = k * P
        w = 2 * math.pi / 5.0
        self.meas.q[:] = 0.05 + 0.1 * math.sin(w * t)
        self.meas.dq[:] = 0.1 * w * math.cos(w * t)
        self.ref.q[:] = self.meas.q
        self.ref.dq[:] = self.meas.dq
        self.meas.fresh[:] = True
        self.meas.fault[:] = False
        self.meas.alive[:] = True
        self.meas.enabled[:] = True
        self.meas.estop = False

    def step(self, start: float | None = None, overrun: bool = False, tau_cmd=None) -> np.ndarray:
        t = self.k * P
        tau = self.sup.step(self.k, t, t if start is None else start, overrun, self.meas, self.ref,
                            self.tau_cmd if tau_cmd is None else tau_cmd)
        self.k += 1
        return tau

    def run_nominal(self, n: int) -> None:
        for _ in range(n):
            self.nominal(self.k)
            self.step()
            assert self.sup.fired == 0 and self.sup.state == SafetyState.OK


def safe_torque(f: Feeder, state: SafetyState) -> np.ndarray:
    s = f.cfg.safety
    if state == SafetyState.OFF:
        return np.zeros(N_JOINTS)
    return np.clip(-np.array(s.safe_damping) * f.meas.dq, -s.safe_torque, s.safe_torque)


def check_trip(f: Feeder, tau: np.ndarray, reason: Trip, joint: int) -> None:
    sup = f.sup
    assert sup.trip == reason, (sup.trip, reason)
    assert sup.fired == 1 << int(reason), [t.name for t in Trip if sup.fired >> int(t) & 1]
    assert sup.trip_joint == joint
    expect = SafetyState.OFF if reason in UNTRUSTED else SafetyState.DAMPING
    assert sup.state == expect
    np.testing.assert_allclose(tau, safe_torque(f, expect))
    assert np.isfinite(tau).all()
    assert sup.events and sup.events[0].reason == reason.name.lower()
    if expect == SafetyState.OFF:
        assert sup.wants_quick_stop


def test_nominal_motion_never_trips_with_pd_on_the_mock():
    cfg = ExowalkConfig()
    traj = synthetic_trajectory(period=5.2)
    bus = MockBus(P, q0=traj.q[0], inertia=0.1, damping=2.0)
    pd = PDController(cfg.control.pd)
    sup = IMPL[0](cfg.hardware)
    sup.armed = True
    bus.enable()
    meas, ref = JointState(), Reference()
    for k in range(3000):
        bus.read(meas)
        traj.sample_into(k * P, ref)
        tau = sup.step(k, k * P, k * P, False, meas, ref, pd.step(k * P, meas.q, meas.dq, ref))
        assert sup.fired == 0, k
        bus.write(tau)
    assert sup.state == SafetyState.OK and not sup.events


def test_estop_request_and_bus_input():
    f = Feeder()
    f.run_nominal(50)
    f.nominal(f.k)
    f.sup.request_estop()
    check_trip(f, f.step(), Trip.ESTOP, -1)
    g = Feeder()
    g.run_nominal(50)
    g.nominal(g.k)
    g.meas.estop = True
    check_trip(g, g.step(), Trip.ESTOP, -1)


def test_loop_watchdog_on_a_long_gap():
    f = Feeder()
    f.run_nominal(50)
    f.nominal(f.k)
    gap = f.cfg.safety.watchdog_periods * P
    # a gap just inside the limit does not trip
    tau = f.step(start=(f.k - 1) * P + 0.9 * gap)
    assert f.sup.fired == 0
    f.nominal(f.k)
    tau = f.step(start=(f.k - 2) * P + 0.9 * gap + 1.1 * gap)
    check_trip(f, tau, Trip.LOOP_WATCHDOG, -1)


def test_overrun_trips_only_after_the_consecutive_limit():
    f = Feeder()
    f.run_nominal(10)
    limit = f.cfg.max_consecutive_overruns
    for _ in range(limit):
        f.nominal(f.k)
        f.step(overrun=True)
        assert f.sup.fired == 0
    f.nominal(f.k)
    f.step(overrun=False)  # the streak is broken
    for _ in range(limit):
        f.nominal(f.k)
        f.step(overrun=True)
        assert f.sup.fired == 0
    f.nominal(f.k)
    check_trip(f, f.step(overrun=True), Trip.OVERRUN, -1)


@pytest.mark.parametrize("what", ["fault", "disabled"])
def test_drive_fault(what):
    f = Feeder()
    f.run_nominal(20)
    f.nominal(f.k)
    if what == "fault":
        f.meas.fault[2] = True
        f.meas.error_code[2] = 0x2310
    else:
        f.meas.enabled[2] = False
    check_trip(f, f.step(), Trip.DRIVE_FAULT, 2)


def test_drive_lost():
    f = Feeder()
    f.run_nominal(20)
    f.nominal(f.k)
    f.meas.alive[3] = False
    check_trip(f, f.step(), Trip.DRIVE_LOST, 3)


def test_stale_feedback_trips_in_the_cycle_after_max_stale_cycles_not_before():
    f = Feeder()
    f.run_nominal(20)
    n = f.sup.max_stale_cycles
    assert n == stale_limit(f.cfg) == 19  # the default at 1 ms
    for i in range(n):
        f.nominal(f.k)
        f.meas.fresh[1] = False
        f.step()
        assert f.sup.fired == 0, i
    f.nominal(f.k)
    f.meas.fresh[1] = False
    check_trip(f, f.step(), Trip.STALE_FEEDBACK, 1)
    assert f.sup.trip_value == n + 1 and f.sup.trip_limit == n


def test_the_stale_default_follows_the_period():
    cfg = HardwareConfig()
    got = {}
    for period in (0.001, 0.002, 0.004, 0.01):
        cfg.period = period
        got[period] = stale_limit(cfg)
    assert got == {0.001: 19, 0.002: 9, 0.004: 4, 0.01: 2}
    cfg.safety.max_stale_cycles = 4
    assert stale_limit(cfg) == 4


@pytest.mark.parametrize("held", [1, 3])
def test_a_late_frame_is_no_jump_but_a_real_jump_after_it_is(held):
    """A sample after ``held`` stale ones may carry held+1 cycles of motion, not more."""
    s = HardwareConfig().safety
    for extra, trips in ((0.9, False), (1.1, True)):
        f = Feeder()
        f.run_nominal(20)
        f.nominal(f.k)
        q = f.meas.q.copy()
        for _ in range(held):
            f.meas.fresh[2] = False  # the bus holds the last sample
            f.step()
            assert f.sup.fired == 0
        f.nominal(f.k)
        f.meas.q[:] = q
        f.meas.q[2] = q[2] + extra * (held + 1) * s.jump_limit
        f.ref.q[:] = f.meas.q
        tau = f.step()
        if trips:
            check_trip(f, tau, Trip.ENCODER_JUMP, 2)
            assert f.sup.trip_limit == pytest.approx((held + 1) * s.jump_limit)
        else:
            assert f.sup.fired == 0 and f.sup.state == SafetyState.OK


def test_after_a_late_frame_the_next_jump_is_judged_per_cycle_again():
    f = Feeder()
    s = f.cfg.safety
    f.run_nominal(20)
    f.nominal(f.k)
    q = f.meas.q.copy()
    f.meas.fresh[0] = False
    f.step()
    f.nominal(f.k)
    f.meas.q[:] = q
    f.meas.q[0] += 1.8 * s.jump_limit  # two cycles' worth after one held sample: fine
    f.ref.q[:] = f.meas.q
    f.step()
    assert f.sup.fired == 0
    f.meas.q[0] += 1.2 * s.jump_limit  # one cycle later, more than one cycle's worth
    f.ref.q[:] = f.meas.q
    check_trip(f, f.step(), Trip.ENCODER_JUMP, 0)


@pytest.mark.parametrize("field,value", [("q", np.nan), ("dq", np.nan), ("q", np.inf)])
def test_sensor_nan_never_becomes_a_torque(field, value):
    f = Feeder()
    f.run_nominal(20)
    f.nominal(f.k)
    getattr(f.meas, field)[4] = value
    tau = f.step()
    check_trip(f, tau, Trip.SENSOR_NAN, 4)
    # and the NaN keeps being refused afterwards
    for _ in range(5):
        tau = f.step()
        assert np.isfinite(tau).all() and not tau.any()


def test_encoder_jump():
    f = Feeder()
    f.run_nominal(20)
    f.nominal(f.k)
    f.meas.q[5] += 0.9 * f.cfg.safety.jump_limit
    f.ref.q[5] = f.meas.q[5]
    f.step()
    assert f.sup.fired == 0
    f.nominal(f.k)
    f.meas.q[5] += 2.0 * f.cfg.safety.jump_limit
    f.ref.q[5] = f.meas.q[5]
    check_trip(f, f.step(), Trip.ENCODER_JUMP, 5)


def test_encoder_stuck_only_while_the_reference_moves():
    f = Feeder()
    f.run_nominal(20)
    n = f.cfg.safety.stuck_cycles
    # standing still with a still reference: never stuck
    f.nominal(f.k)
    q = f.meas.q.copy()
    for _ in range(n + 10):
        f.meas.q[:] = q
        f.meas.dq[:] = 0.0
        f.ref.q[:] = q
        f.ref.dq[:] = 0.0
        f.step()
        assert f.sup.fired == 0
    # the reference moves (slowly, within the tracking limit), joint 0's reading does not
    for i in range(n):
        f.ref.dq[:] = 0.5
        f.ref.q[:] = q + 0.0005 * i
        f.meas.q[:] = q + 0.0005 * i
        f.meas.q[0] = q[0]
        f.meas.dq[:] = 0.5
        f.meas.dq[0] = 0.0
        tau = f.step()
        if i < n - 1:
            assert f.sup.fired == 0, i
    check_trip(f, tau, Trip.ENCODER_STUCK, 0)


@pytest.mark.parametrize("side", ["max", "min"])
def test_position_limit_trips_at_the_crossing_cycle(side):
    f = Feeder()
    s = f.cfg.safety
    j = INDEX["lkp"]
    lim = s.q_max[j] if side == "max" else s.q_min[j]
    sign = 1.0 if side == "max" else -1.0
    f.run_nominal(5)
    f.nominal(f.k)
    step = 0.001
    q = lim - sign * 30 * step
    f.sup.reset()  # start the approach here (no jump from the nominal pose)
    while True:
        f.meas.q[j] = q
        f.meas.dq[j] = sign * step / P
        f.ref.q[j] = q
        f.ref.dq[j] = f.meas.dq[j]
        tau = f.step()
        crossed = q > lim if side == "max" else q < lim
        if not crossed:
            assert f.sup.fired == 0
            q += sign * step
            continue
        break
    check_trip(f, tau, Trip.POSITION_LIMIT, j)
    assert f.sup.trip_limit == lim


def test_velocity_limit():
    f = Feeder()
    f.run_nominal(20)
    j = INDEX["rhp"]
    vmax = f.cfg.safety.velocity_limit[j]
    f.nominal(f.k)
    f.meas.dq[j] = -0.99 * vmax
    f.step()
    assert f.sup.fired == 0
    f.meas.dq[j] = -1.01 * vmax
    f.ref.dq[j] = f.meas.dq[j]
    tau = f.step()
    check_trip(f, tau, Trip.VELOCITY_LIMIT, j)
    assert tau[j] > 0  # the damping brakes the motion


def test_tracking_error():
    f = Feeder()
    f.run_nominal(20)
    j = INDEX["lhr"]
    emax = f.cfg.safety.tracking_error_limit[j]
    f.nominal(f.k)
    f.ref.q[j] = f.meas.q[j] + 0.99 * emax
    f.step()
    assert f.sup.fired == 0
    f.nominal(f.k)
    f.ref.q[j] = f.meas.q[j] - 1.01 * emax
    check_trip(f, f.step(), Trip.TRACKING_ERROR, j)


def test_command_nan_from_the_controller():
    f = Feeder()
    f.run_nominal(20)
    f.nominal(f.k)
    cmd = np.full(N_JOINTS, 1.0)
    cmd[1] = np.nan
    check_trip(f, f.step(tau_cmd=cmd), Trip.COMMAND_NAN, 1)


# -- states and transitions ---------------------------------------------------------------------
def test_damping_turns_off_after_safe_damp_time_and_off_is_terminal():
    f = Feeder()
    f.run_nominal(10)
    f.sup.request_estop()
    f.nominal(f.k)
    f.step()
    assert f.sup.state == SafetyState.DAMPING and not f.sup.wants_quick_stop
    f.sup.estop_request = False
    n = int(round(f.cfg.safety.safe_damp_time / P))
    for _ in range(n - 1):
        f.nominal(f.k)
        f.step()
        assert f.sup.state == SafetyState.DAMPING
    f.nominal(f.k)
    tau = f.step()
    assert f.sup.state == SafetyState.OFF and f.sup.wants_quick_stop and not tau.any()
    assert f.sup.events[-1].reason == "damp_time_elapsed"
    # OFF stays OFF even when everything is fine again
    for _ in range(20):
        f.nominal(f.k)
        assert not f.step().any()
        assert f.sup.state == SafetyState.OFF
    assert f.sup.trip == Trip.ESTOP  # the first reason is kept
    f.sup.reset()
    assert f.sup.state == SafetyState.OK
    f.run_nominal(10)


def test_damping_goes_off_at_once_on_a_sensor_fault():
    f = Feeder()
    f.run_nominal(10)
    f.sup.request_estop()
    f.nominal(f.k)
    f.step()
    assert f.sup.state == SafetyState.DAMPING
    f.nominal(f.k)
    f.meas.dq[0] = np.nan
    tau = f.step()
    assert f.sup.state == SafetyState.OFF and not tau.any()
    assert f.sup.events[-1].reason == "sensor_nan"
    assert f.sup.trip == Trip.ESTOP


# -- shaping in OK --------------------------------------------------------------------------------
def test_torque_clamp_per_joint():
    cfg = HardwareConfig()
    cfg.safety.torque_limit = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
    f = Feeder(cfg)
    f.nominal(0)
    tau = f.step(tau_cmd=np.array([100.0, -100.0, 5.0, -5.0, 55.0, -61.0]))
    np.testing.assert_allclose(tau, [10.0, -20.0, 5.0, -5.0, 50.0, -60.0])
    assert f.sup.sat_mask == 0b110011
    assert f.sup.state == SafetyState.OK


def test_soft_limits_push_back_and_damp_only_inside_the_zone():
    f = Feeder()
    s = f.cfg.safety
    j = INDEX["rkp"]
    zero = np.zeros(N_JOINTS)
    f.nominal(0)
    f.meas.dq[:] = 0.0
    f.ref.dq[:] = 0.0
    # outside the zone: no change
    f.meas.q[j] = f.ref.q[j] = s.q_max[j] - 1.5 * s.soft_zone
    f.sup.reset()  # teleporting is a jump: start afresh at each pose
    assert f.step(tau_cmd=zero)[j] == 0.0 and f.sup.soft_mask == 0
    assert f.sup.state == SafetyState.OK
    # inside the upper zone, still: wall only
    pen = 0.5 * s.soft_zone
    f.meas.q[j] = f.ref.q[j] = s.q_max[j] - s.soft_zone + pen
    f.sup.reset()
    tau = f.step(tau_cmd=zero)
    assert tau[j] == pytest.approx(-s.soft_stiffness * pen)
    assert f.sup.soft_mask == 1 << j
    # moving toward the limit adds damping; moving away does not
    f.meas.dq[j] = 0.4
    assert f.step(tau_cmd=zero)[j] == pytest.approx(-s.soft_stiffness * pen - s.soft_damping * 0.4)
    f.meas.dq[j] = -0.4
    assert f.step(tau_cmd=zero)[j] == pytest.approx(-s.soft_stiffness * pen)
    # lower zone: pushes up
    f.meas.dq[j] = -0.4
    f.meas.q[j] = f.ref.q[j] = s.q_min[j] + s.soft_zone - pen
    f.sup.reset()
    assert f.step(tau_cmd=zero)[j] == pytest.approx(s.soft_stiffness * pen + s.soft_damping * 0.4)
    assert f.sup.state == SafetyState.OK


def test_held_samples_are_not_counted_as_a_stuck_encoder():
    f = Feeder()
    f.run_nominal(20)
    n = f.cfg.safety.stuck_cycles
    f.nominal(f.k)
    q = f.meas.q.copy()
    fresh_count = 0
    for i in range(2 * n + 4):
        fresh = i % 2 == 0  # every other sample is a held one (never max_stale_cycles in a row)
        f.ref.dq[:] = 0.5
        f.ref.q[:] = q + 0.0002 * i
        f.meas.q[:] = q + 0.0002 * i
        f.meas.q[0] = q[0]
        f.meas.fresh[:] = True
        f.meas.fresh[0] = fresh
        fresh_count += fresh
        tau = f.step()
        if fresh_count <= n:  # the first fresh sample still differs from the one before it
            assert f.sup.fired == 0, i
        else:
            break
    check_trip(f, tau, Trip.ENCODER_STUCK, 0)


def test_check_reference_refuses_what_the_supervisor_would_stop():
    from exowalk.errors import ExowalkError
    from exowalk.hardware.supervisor import check_reference

    cfg = HardwareConfig()
    traj = synthetic_trajectory(5.2)
    assert check_reference(traj, cfg) == []
    fast = synthetic_trajectory(0.5)  # ten times faster: hips beyond 90 % of 3 rad/s
    with pytest.raises(ExowalkError) as e:
        check_reference(fast, cfg)
    assert e.value.field == "hardware.safety.velocity_limit" and "lhp" in e.value.problem
    cfg.safety.q_max[1] = math.radians(44.0)  # the synthetic knee goes to 45 deg
    with pytest.raises(ExowalkError) as e:
        check_reference(traj, cfg)
    assert "lkp" in e.value.problem
    cfg.safety.q_max[1] = math.radians(48.0)  # inside the limit, in the soft zone: a warning
    assert any("lkp" in w for w in check_reference(traj, cfg))


def test_a_sample_the_bus_dates_later_may_carry_more_motion():
    """A late frame followed by a punctual one: no read was stale, but two frames came by this
    read, so the bus says the two samples lie two periods apart (``meas.periods``)."""
    s = HardwareConfig().safety
    for periods, trips in ((1, True), (2, False)):
        f = Feeder()
        f.run_nominal(20)
        f.nominal(f.k)
        f.meas.q[3] = f.sup.q_fresh[3] + 1.5 * s.jump_limit
        f.ref.q[3] = f.meas.q[3]
        f.meas.periods[3] = periods
        tau = f.step()
        if trips:
            check_trip(f, tau, Trip.ENCODER_JUMP, 3)
        else:
            assert f.sup.fired == 0
