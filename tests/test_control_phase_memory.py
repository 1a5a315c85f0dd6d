"""The repetitive memory indexed by gait phase (beyond the paper): the phase of the reference
(sample_into, the sim loop's table, the real-time loop agree), the memory's rule (a bin holds
the value of its last visit in an earlier cycle, 0 before), exact equivalence with the time
memory at a constant period, and a change of walking speed on a small plant: the phase memory
keeps what it learned, the time memory does not."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.config.control import ARCConfig
from exowalk.control.arc import ARCController
from exowalk.control.memory import PhaseMemory, phase_position, phase_read, phase_write
from exowalk.control.registry import make_controller, names
from exowalk.errors import ExowalkError
from exowalk.planning.trajectory import JointTrajectory, Reference, SpeedSchedule, gait_phase

PAPER = config_from_dict({"control": {"arc": {"design": "paper"}}})  # the paper's literal design

N = 6
DT = 0.001


def _sine_trajectory(T, start=0.0, cycles=2):
    t = np.arange(int(round((start + cycles * T) / DT)) + 1) * DT
    a = 2 * np.pi / T * np.clip(t - start, 0.0, None)[:, None] + np.arange(N) * 0.7
    w = 2 * np.pi / T
    moving = (t >= start)[:, None]
    return JointTrajectory(DT, 0.3 * np.sin(a), moving * 0.3 * w * np.cos(a),
                           moving * -0.3 * w * w * np.sin(a), T, start)


# -- the gait phase ------------------------------------------------------------------------------
def test_phase_closed_form_and_sim_table_agree():
    from exowalk.sim.loop import phase_table

    tr = _sine_trajectory(0.3, start=0.1)
    t = np.concatenate([np.arange(1200) * DT, np.linspace(0.0, 1.3, 777)])  # grid and off-grid
    ref = Reference()
    got = np.array([tr.sample_into(x, ref).phase for x in t])
    assert np.array_equal(got, phase_table(tr, t))
    want = np.where(t < 0.1 - 1e-9, -1.0, np.mod(t - 0.1, 0.3) / 0.3)
    close = np.abs(got - want) < 1e-9
    wrapped = np.abs(np.abs(got - want) - 1.0) < 1e-9  # a rounding of t / T to the next cycle
    assert np.all(close | wrapped) and np.all((got == -1.0) | ((got >= 0) & (got < 1)))
    assert Reference().phase == -1.0


def test_sim_loop_and_realtime_loop_feed_the_same_phase(tmp_path):
    from exowalk.hardware.bus import MockBus
    from exowalk.hardware.loop import RealtimeLoop
    from exowalk.sim.loop import simulate
    from synthetic import synthetic_trajectory

    class Recorder:
        name = "recorder"

        def __init__(self):
            self.seen, self.tau = [], np.zeros(N)

        def reset(self):
            pass

        def step(self, t, q, dq, ref):
            self.seen.append((t, ref.phase))
            return self.tau

    tr = _sine_trajectory(0.25, start=0.05)
    rec = Recorder()
    simulate(ExowalkConfig(), rec, tr, duration=0.4)
    t, ph = np.array(rec.seen).T
    assert np.array_equal(ph, [tr.phase(x) for x in t]) and np.any(ph == -1.0) and ph.max() > 0.9

    cfg = ExowalkConfig()
    hw = cfg.hardware
    hw.realtime, hw.start_ramp, hw.stop_fade = False, 0.05, 0.02
    hw.max_consecutive_overruns, hw.safety.watchdog_periods = 100000, 100000.0
    tr = synthetic_trajectory(0.8)  # within the supervisor's velocity limits
    bus = MockBus(hw.period, q0=tr.q[0], inertia=0.1, damping=2.0)
    rec = Recorder()
    from exowalk.hardware.realtime import VirtualClock

    # on a virtual clock: the cycles do not depend on how loaded the machine is
    first = []  # how many calls the warm-up made, outside the clock
    RealtimeLoop(hw, bus, rec, tr, tmp_path, duration=0.35, install_signals=False, stops="fade",
                 clock=VirtualClock(), hook=lambda loop, k: first.append(len(rec.seen)) if k == 0 else None).run()
    t, ph = np.array(rec.seen[first[0]:]).T
    ref = Reference()
    ramp = ph == -1.0  # the start ramp (controller time held at 0) has no gait phase
    assert np.all(t[ramp] == 0.0) and ramp.sum() >= 40 and np.all(ramp[:ramp.sum()])
    assert np.array_equal(ph[~ramp], [tr.sample_into(x, ref).phase for x in t[~ramp]])
    assert ph.max() > 0.3


def test_retimed_and_speed_schedule():
    tr = _sine_trajectory(0.4, start=0.1)
    slow = tr.retimed(1.25)
    assert slow.period == pytest.approx(0.5) and slow.periodic_start == pytest.approx(0.1)
    for tau in (0.0, 0.0375, 0.21, 0.33):  # source time since the periodic start
        q, dq, ddq = tr.sample(0.1 + tau)
        q2, dq2, ddq2 = slow.sample(0.1 + 1.25 * tau)
        assert np.allclose(q2, q, atol=1e-9) and np.allclose(dq2, dq / 1.25, atol=1e-7)
        assert np.allclose(ddq2, ddq / 1.5625, atol=1e-2)  # ddq is linear between samples
        assert slow.phase(0.1 + 1.25 * tau) == pytest.approx(tr.phase(0.1 + tau), abs=1e-9)
    sched = SpeedSchedule(tr, 1.25, switch_cycle=2)
    ts = sched.t_switch
    assert ts == pytest.approx(0.9)
    assert sched.phase(ts - DT) == pytest.approx(1 - DT / 0.4) and sched.phase(ts) == 0.0
    assert sched.phase(ts + 0.25) == pytest.approx(0.5)
    a, b = sched.sample(ts - DT), sched.sample(ts)
    assert np.allclose(b[0], a[0] + DT * a[1], atol=1e-4)  # q continuous across the switch
    with pytest.raises(ExowalkError):
        tr.retimed(0.0)


# -- the memory ----------------------------------------------------------------------------------
@given(st.integers(2, 40), st.integers(2, 90), st.integers(1, 4))
@settings(max_examples=60, deadline=None)
def test_a_read_never_sees_this_cycles_writes(bins, ticks, cycles):
    """Writing c + 1 in cycle c: cycle 0 reads 0 (nothing visited yet), later cycles read a value
    of an earlier cycle, and exactly c's predecessor wherever every bin is visited each cycle."""
    m = PhaseMemory(bins, 1)
    out, val = np.zeros(1), np.zeros(1)
    for c in range(cycles + 1):
        for j in range(ticks):
            x = phase_position(j / ticks, bins, m.state)
            assert m.state[1] == c
            phase_read(m.buf, m.stamp, x, m.state[1], out)
            if c == 0:
                assert out[0] == 0.0
            else:
                assert 0.0 <= out[0] <= c + 1e-12
                if ticks >= bins:
                    assert out[0] == pytest.approx(c, rel=1e-12)
            val[0] = c + 1
            phase_write(m.buf, m.stamp, x, m.state[1], val)


def _inputs(rng, steps, T, t_learn):
    for i in range(steps):
        t = i * DT
        a = 2 * np.pi * t / 0.05 + np.arange(N)
        r = Reference(q=0.3 * np.sin(a), dq=0.3 * 40 * np.pi * np.cos(a), ddq=-3 * np.sin(a), t=t,
                      phase=gait_phase(t, t_learn, T))
        yield t, r.q + rng.normal(0, 0.003, N), r.dq + rng.normal(0, 0.05, N), r


@pytest.mark.parametrize("law, observer, rbf, s_signal", [
    ("full", True, True, "time"), ("partial", True, True, "time"), ("full", False, False, "z"),
])
def test_phase_memory_reproduces_time_memory_at_constant_period(law, observer, rbf, s_signal):
    """Same inputs, both memories, T / dt = 37 ticks and 37 bins: every tick lands on a bin, each
    bin is read one period after it was written: the torques are equal bit for bit."""
    rng = np.random.default_rng(3)
    C = np.hstack([rng.normal(0, 0.3, (64, N)), rng.normal(0, 1.0, (64, N)), rng.normal(0, 3.0, (64, N))])
    kw = dict(dt=DT, period=0.037, t_learn=0.01, centres=C, law=law, observer=observer, rbf=rbf,
              torque_limit=np.full(N, 5.0))
    cfg = ARCConfig(s_signal=s_signal)
    a = ARCController(cfg, **kw)
    b = ARCController(cfg.model_copy(update={"memory": "phase"}), **kw)
    assert b.memory.bins == 37
    for t, q, dq, r in _inputs(rng, 300, 0.037, 0.01):
        ta = a.step(t, q, dq, r).copy()
        tb = b.step(t, q, dq, r)
        assert np.array_equal(ta, tb)
        assert np.array_equal(a.signals()["phi"], b.signals()["phi"])
    assert np.any(a.signals()["phi"] != 0.0)


anyf = st.floats(allow_nan=True, allow_infinity=True)


@given(arrays(np.float64, N, elements=anyf), anyf, anyf)
@settings(max_examples=100, deadline=None)
def test_no_nan_torque_with_any_phase(q, t, phase):
    c = ARCController(ARCConfig(memory="phase", phase_bins=5), dt=DT, period=4 * DT,
                      centres=np.zeros((8, 3 * N)), torque_limit=np.full(N, 60.0))
    r = Reference()
    for i in range(7):
        r.phase = (i % 4) / 4
        c.step(i * DT, np.full(N, 0.01), np.zeros(N), r)
    r.phase = phase
    tau = c.step(t, q, np.zeros(N), r)
    assert np.isfinite(tau).all() and np.all(np.abs(tau) <= 60.0)
    if not (phase < 1.0) or not np.isfinite(q).all() or not np.isfinite(t):
        assert np.all(tau == 0.0) and c.signals()["input_fault"][0] == 1.0
    assert np.isfinite(c.memory.buf).all() and np.all(np.abs(c.memory.buf) <= 1.0)
    r.phase = 0.75
    assert np.isfinite(c.step(8 * DT, np.full(N, 0.01), np.zeros(N), r)).all()
    assert c.signals()["input_fault"][0] == 0.0


def test_config_and_variants():
    assert {"arc-phase", "arc-rlc-phase"} <= set(names())
    cfg = PAPER
    tr = _sine_trajectory(0.5)
    c = make_controller("arc-phase", cfg, tr)
    assert c.memory_kind == "phase" and c.memory.bins == 500
    assert make_controller("arc", cfg, tr).memory_kind == "time"
    cfg2 = config_from_dict({"control": {"arc": {"design": "paper", "memory": "phase", "phase_bins": 64}}})
    assert make_controller("arc-rlc", cfg2, tr).memory.bins == 64
    for data, field in [({"control": {"arc": {"memory": "tick"}}}, "control.arc.memory"),
                        ({"control": {"arc": {"phase_bins": 1}}}, "control.arc.phase_bins")]:
        with pytest.raises(ExowalkError) as e:
            config_from_dict(data)
        assert e.value.field == field


# -- a change of walking speed on a small plant ---------------------------------------------------
T1, CYCLES1, CYCLES2 = 1.0, 6, 3
J_TOY = 1.5e-3 * np.array([1, 1, 1, 0.2, 1, 1])  # as tests/test_control_arc.py: 1.5x the M_d scale
B_TOY, G_TOY = 0.01, 2.0


def _toy_f(ph, q, dq, tau):
    x = 2 * np.pi * ph
    D = 0.6 * np.sin(x + 0.3) + 0.3 * np.cos(2 * x)  # periodic in the gait phase
    return dq, (tau - B_TOY * dq - G_TOY * np.sin(q) - D) / J_TOY


def speed_change_run(ctrl, k):
    """Joints J q'' + b q' + G sin q + D(phase) = tau (RK4 at 0.5 ms, torque held over 1 ms),
    CYCLES1 cycles of period T1, then CYCLES2 of k T1. Returns the mean over the joints of
    the RMSE per cycle [rad] before and after the switch, and the largest |tau| and |phi|."""
    tr = _sine_trajectory(T1)
    sched = SpeedSchedule(tr, k, CYCLES1)
    ref = Reference()
    q, dq = tr.q[0].copy(), tr.dq[0].copy()
    h = DT / 2
    n1 = int(round(CYCLES1 * T1 / DT))
    n2 = int(round(CYCLES2 * k * T1 / DT))
    err = np.empty((n1 + n2, N))
    tau_max = phi_max = 0.0
    for k in range(n1 + n2):
        t = k * DT
        sched.sample_into(t, ref)
        tau = ctrl.step(t, q, dq, ref).copy()
        if not np.isfinite(tau).all():
            raise AssertionError(f"non-finite torque at t = {t}")
        tau_max = max(tau_max, np.abs(tau).max())
        phi_max = max(phi_max, np.abs(ctrl.signals()["phi"]).max())
        err[k] = q - ref.q
        for _ in range(2):
            p0, pm, p1 = sched.phase(t), sched.phase(t + h / 2), sched.phase(t + h)
            k1 = _toy_f(p0, q, dq, tau)
            k2 = _toy_f(pm, q + h / 2 * k1[0], dq + h / 2 * k1[1], tau)
            k3 = _toy_f(pm, q + h / 2 * k2[0], dq + h / 2 * k2[1], tau)
            k4 = _toy_f(p1, q + h * k3[0], dq + h * k3[1], tau)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq = dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += h
    rm = lambda e, c: np.sqrt((e.reshape(c, -1, N) ** 2).mean(axis=1)).mean(axis=1)  # noqa: E731
    return rm(err[:n1], CYCLES1), rm(err[n1:], CYCLES2), tau_max, phi_max


@pytest.mark.parametrize("k", [1.25, 0.8])  # walking slower (the brief's case), faster
def test_phase_memory_survives_a_change_of_walking_speed(k):
    cfg = PAPER
    tr = _sine_trajectory(T1)
    t_before, t_after, t_tau, t_phi = speed_change_run(make_controller("arc", cfg, tr), k)
    p_before, p_after, p_tau, p_phi = speed_change_run(make_controller("arc-phase", cfg, tr), k)
    print("time memory  RMSE/cycle [deg]", np.round(np.degrees(t_before), 4), np.round(np.degrees(t_after), 4))
    print("phase memory RMSE/cycle [deg]", np.round(np.degrees(p_before), 4), np.round(np.degrees(p_after), 4))
    assert np.array_equal(t_before, p_before)  # same period, bins = T / dt: the same controller
    assert np.all(np.diff(p_before) < 0)  # it learns at T1
    converged = p_before[-1]
    assert p_after[0] < 1.2 * converged  # after the switch: still near the converged error
    assert t_after[0] > 1.4 * converged  # the time memory is misaligned: the error jumps
    assert t_after[-1] > 2.5 * converged  # and grows
    assert np.all(p_after < t_after)
    for tau, phi in ((t_tau, t_phi), (p_tau, p_phi)):
        assert np.isfinite(tau) and phi <= 1.0


def test_simulate_follows_a_speed_schedule():
    from exowalk.sim.loop import simulate

    tr = _sine_trajectory(0.3, start=0.05)
    sched = SpeedSchedule(tr, 1.25, 2)
    cfg = PAPER
    log = simulate(cfg, make_controller("arc-phase", cfg, tr), sched, duration=1.2)
    for k in (0, 400, 649, 650, 651, 1199):  # t_switch = 0.65 s
        q, dq, _ = sched.sample(log.t[k])
        assert np.array_equal(log.qd[k], q) and np.array_equal(log.dqd[k], dq)
    assert np.isfinite(log.tau).all() and np.abs(log.signals["phi"]).max() <= 1.0
