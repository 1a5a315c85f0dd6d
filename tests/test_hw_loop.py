"""The real-time loop: phases, overrun policies, trips in the log, signals, the sim backend.

Timing figures are printed, never asserted (the test machine is shared)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from exowalk.config import ExowalkConfig
from exowalk.control.pd import PDController
from exowalk.hardware.backends import open_backend, reference_trajectory
from exowalk.hardware.bus import MockBus
from exowalk.hardware.log import read_log
from exowalk.hardware.loop import RealtimeLoop, smoothstep
from exowalk.hardware.realtime import VirtualClock
from exowalk.joints import JOINTS, columns
from synthetic import synthetic_trajectory

RELAXED_TOML = """
[hardware]
max_consecutive_overruns = 100000
hold_time = 0.2

[hardware.safety]
watchdog_periods = 100000.0
"""


def relaxed_config(tmp_path):
    """A config whose timing trips (overruns, loop watchdog) do not fire on a loaded test machine."""
    p = tmp_path / "relaxed.toml"
    p.write_text(RELAXED_TOML)
    return str(p)


def _cfg(**hw):
    cfg = ExowalkConfig()
    cfg.hardware.realtime = False
    cfg.hardware.start_ramp = 0.2
    cfg.hardware.stop_fade = 0.1
    cfg.hardware.hold_time = 0.1
    cfg.hardware.max_consecutive_overruns = 100000  # the test machine is shared: no timing trips
    cfg.hardware.safety.watchdog_periods = 100000.0
    for k, v in hw.items():
        setattr(cfg.hardware, k, v)
    return cfg


def _run(tmp_path, cfg, duration=0.5, hook=None, bus=None, traj=None, clock=None):
    traj = traj or synthetic_trajectory(5.2)
    bus = bus or MockBus(cfg.hardware.period, q0=traj.q[0] - 0.02, inertia=0.1, damping=2.0)
    loop = RealtimeLoop(cfg.hardware, bus, PDController(cfg.control.pd), traj, tmp_path, duration=duration,
                        install_signals=False, hook=hook, clock=clock)
    res = loop.run()
    return res, read_log(tmp_path / "log.csv"), bus


def test_smoothstep_ends():
    assert smoothstep(0.0) == (0.0, 0.0, 0.0)
    assert smoothstep(1.0) == (1.0, 0.0, 0.0)
    s, ds, _ = smoothstep(0.5)
    assert s == pytest.approx(0.5) and ds == pytest.approx(1.875)


def test_phases_ramp_gait_stopping_standing_fade_done_and_the_log(tmp_path):
    cfg = _cfg()
    traj = synthetic_trajectory(5.2)
    res, d, bus = _run(tmp_path, cfg, duration=0.5, traj=traj, clock=VirtualClock())  # the loop's logic, not its timing
    assert res.safety == "ok" and res.stop_reason == "duration reached"
    assert (d.cycle.to_numpy() == np.arange(len(d))).all()
    for c in ["cycle", "wall_time", "t", "lateness_us", "compute_us", "phase", "safety", "trip"] + columns("tau"):
        assert c in d.columns
    phases = list(dict.fromkeys(d.phase))
    assert phases == ["ramp", "gait", "stopping", "standing", "fade", "done"]
    # the ramp starts at the measured pose and ends on the gait's first pose
    ramp = d[d.phase == "ramp"]
    np.testing.assert_allclose(ramp[columns("qd")].iloc[0], traj.q[0] - 0.02, atol=1e-12)
    np.testing.assert_allclose(ramp[columns("dqd")].iloc[0], 0.0, atol=1e-12)
    g = d[d.phase == "gait"].iloc[0]
    np.testing.assert_allclose(g[columns("qd")].to_numpy(float), traj.sample(g.t_gait)[0], atol=1e-9)
    # no DCM plan here: the joint-space stop ends on the gait's first pose, held for hold_time
    stand = d[d.phase == "standing"]
    np.testing.assert_allclose(stand[columns("qd")].to_numpy(), np.tile(traj.q[0], (len(stand), 1)), atol=1e-12)
    assert (stand.t.iloc[-1] - stand.t.iloc[0]) == pytest.approx(cfg.hardware.hold_time, abs=2e-3)
    assert res.timing["stop"]["planner"] == "joint"
    # the fade takes the torque to zero, and the drives end disabled
    done = d[d.phase == "done"]
    assert (done[columns("tau")].abs().to_numpy() == 0).all()
    fade = d[d.phase == "fade"]
    assert len(fade) > 0 and (fade.t - fade.t.iloc[0]).max() <= cfg.hardware.stop_fade + 1e-9
    assert not bus.enabled
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["cycles"] == len(d)
    for k in ("p50", "p99", "p999", "max", "count"):
        assert k in timing["lateness_us"]
    assert set(timing["realtime"]) == {"cpu_affinity", "sched_fifo", "mlockall", "timer_slack"}
    print("mock loop, lateness us:", timing["lateness_us"], "overruns", timing["overruns"])


def test_a_trip_is_in_the_log_with_reason_joint_values_and_safe_torque_in_its_cycle(tmp_path):
    cfg = _cfg()
    K = 300

    def hook(loop, k):
        if k == K:
            loop.bus.nan_joint = 3

    res, d, bus = _run(tmp_path, cfg, duration=1.0, hook=hook)
    assert res.safety == "off" and res.trip == "sensor_nan"
    row = d[d.cycle == K].iloc[0]
    assert row.safety == "off" and row.trip == "sensor_nan" and row.trip_joint == "rkp"
    assert (d[d.cycle >= K][columns("tau")].to_numpy() == 0).all()  # safe state in the same cycle
    assert (d[d.cycle < K].safety == "ok").all() and (d[d.cycle < K].trip_joint == "none").all()
    assert bus.quick_stopped and not bus.enabled
    assert res.stop_reason.startswith("safety trip")
    ev = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert ev[0]["reason"] == "sensor_nan" and ev[0]["joint"] == "rkp" and ev[0]["cycle"] == K
    # no NaN ever reached the (mock) drive: it would have raised


def test_overrun_policy_hold_skips_the_controller_for_one_cycle(tmp_path):
    cfg = _cfg(overrun_policy="hold")
    slow_at = {100, 200}

    class SlowPD(PDController):
        def __init__(self, *a):
            super().__init__(*a)
            self.calls = 0

        def reset(self):
            super().reset()
            self.calls = 0  # the loop's warm-up call is forgotten with the reset

        def step(self, t, q, dq, ref):
            self.calls += 1
            return super().step(t, q, dq, ref)

    ctrl = SlowPD(cfg.control.pd)

    def hook(loop, k):
        if k in slow_at:
            time.sleep(0.0025)

    traj = synthetic_trajectory(5.2)
    loop = RealtimeLoop(cfg.hardware, MockBus(q0=traj.q[0]), ctrl, traj, tmp_path, duration=0.4,
                        install_signals=False, hook=hook)
    res = loop.run()
    d = read_log(tmp_path / "log.csv")
    assert res.safety == "ok"
    for k in slow_at:
        assert d.overrun[k] == 1
    # every overrun (forced or not) cost exactly one controller call
    # (an overrun in the last cycle has no next cycle to hold)
    assert ctrl.calls == len(d) - int(d.overrun.sum()) + int(d.overrun.iloc[-1])
    assert res.timing["skipped_ticks"] >= 2


def test_overrun_policy_stop_trips(tmp_path):
    cfg = _cfg(overrun_policy="stop")

    def hook(loop, k):
        if k == 150:
            time.sleep(0.003)

    res, d, _ = _run(tmp_path, cfg, duration=0.5, hook=hook)
    assert res.trip == "overrun"
    k0 = int(d.cycle[d.overrun == 1].iloc[0])
    assert k0 <= 150 and (d.safety[:k0 + 1] == "ok").all() and d.safety[k0 + 1] == "damping"


def test_overrun_policy_fade(tmp_path):
    cfg = _cfg(overrun_policy="fade", start_ramp=0.05)

    def hook(loop, k):
        if k == 120:
            time.sleep(0.003)

    res, d, _ = _run(tmp_path, cfg, duration=5.0, hook=hook)
    assert res.safety == "ok" and "overrun" in res.stop_reason
    k0 = int(d.cycle[d.overrun == 1].iloc[0])
    assert k0 <= 120 and d.phase[k0] != "fade" and d.phase[k0 + 1] == "fade" and len(d) < 1000


def _cli(args, **kw):
    return subprocess.run([sys.executable, "-m", "exowalk", *args], capture_output=True, text=True, timeout=120, **kw)


def test_run_rejects_bad_arguments_in_one_line(tmp_path):
    r = _cli(["run", "--backend", "nope", "--out", str(tmp_path)])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--backend" in r.stderr
    r = _cli(["run", "--backend", "mock", "--duration", "-1", "--out", str(tmp_path)])
    assert r.returncode == 2 and "--duration" in r.stderr and "Traceback" not in r.stderr


def _tail(path, n=4096) -> bytes:
    with open(path, "rb") as f:
        f.seek(max(0, path.stat().st_size - n))
        return f.read()


def test_sigterm_stops_into_standing_and_exits_cleanly(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "exowalk", "run", "--backend", "mock", "--no-realtime",
                             "--no-estop-key", "--config", relaxed_config(tmp_path), "--out", str(tmp_path / "o")],
                            stderr=subprocess.PIPE, text=True)
    log = tmp_path / "o" / "log.csv"
    t0 = time.time()
    while not (log.exists() and b",gait," in _tail(log)):  # walking (the ramp would end standing)
        assert proc.poll() is None and time.time() - t0 < 60, proc.stderr.read()[-3000:]
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    timing = json.loads((tmp_path / "o" / "timing.json").read_text())
    assert timing["stop_reason"] == "SIGTERM" and timing["safety"] == "ok"
    d = read_log(log)
    assert d.phase.iloc[-1] == "done" and {"stopping", "standing", "fade"} <= set(d.phase)
    assert timing["stop"]["planner"] == "dcm"


def test_sim_backend_holds_its_period_for_two_seconds(tmp_path):
    """The MuJoCo plant in real time under PD: figures printed, not asserted."""
    cfg = _cfg(start_ramp=1.0)
    traj, source = reference_trajectory(cfg)  # the planned gait (synthetic only without a planner)
    bus = open_backend("sim", cfg, q0=np.zeros(6))
    res, d, _ = _run(tmp_path, cfg, duration=2.0, bus=bus, traj=traj)
    lat = res.timing["lateness_us"]
    print(f"\nsim backend ({source} reference), 2 s at 1 kHz, PD: lateness p50 {lat['p50']:.1f} us, "
          f"p99 {lat['p99']:.1f} us, "
          f"p99.9 {lat['p999']:.1f} us, max {lat['max']:.1f} us; compute p50 {res.timing['compute_us']['p50']:.1f} us; "
          f"overruns {res.timing['overruns']}; skipped {res.timing['skipped_ticks']}")
    assert res.safety == "ok", res.timing["events"]
    assert len(d) == res.cycles > 1500
    g = d[d.phase == "gait"]
    err = np.abs(g[columns("q")].to_numpy() - g[columns("qd")].to_numpy()).max(axis=0)
    print("largest tracking error per joint [deg]:", dict(zip(JOINTS, np.degrees(err).round(2))))


def _start_run(tmp_path, **popen):
    proc = subprocess.Popen([sys.executable, "-m", "exowalk", "run", "--backend", "mock", "--no-realtime",
                             "--config", relaxed_config(tmp_path), "--out", str(tmp_path / "o")],
                            stderr=subprocess.PIPE, text=True, **popen)
    log = tmp_path / "o" / "log.csv"
    t0 = time.time()
    while not (log.exists() and log.stat().st_size > 20000):
        assert proc.poll() is None and time.time() - t0 < 60, proc.stderr.read()[-3000:]
        time.sleep(0.02)
    return proc


@pytest.mark.parametrize("how", ["key", "SIGUSR1", "second SIGINT"])
def test_estop_by_key_and_by_signal(tmp_path, how):
    if how == "key":
        import pty

        master, slave = pty.openpty()
        proc = _start_run(tmp_path, stdin=slave)
        time.sleep(0.2)  # the key reader polls every 0.1 s
        os.write(master, b"e")
    elif how == "SIGUSR1":
        proc = _start_run(tmp_path, stdin=subprocess.DEVNULL)
        proc.send_signal(signal.SIGUSR1)
    else:  # the first SIGINT starts the fade, the second is an e-stop
        proc = _start_run(tmp_path, stdin=subprocess.DEVNULL)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    if how == "key":
        os.close(master)
        os.close(slave)
    assert proc.returncode == 3, err  # the run ended in a safety trip
    timing = json.loads((tmp_path / "o" / "timing.json").read_text())
    assert timing["trip"]["reason"] == "estop"
    assert [e["state"] for e in timing["events"]] == ["damping", "off"]


def test_a_controller_that_raises_is_a_safety_trip_not_a_crash(tmp_path):
    cfg = _cfg()

    class Boom(PDController):
        def step(self, t, q, dq, ref):
            if t > 0.1:
                raise RuntimeError("boom")
            return super().step(t, q, dq, ref)

    traj = synthetic_trajectory(5.2)
    bus = MockBus(q0=traj.q[0])
    res = RealtimeLoop(cfg.hardware, bus, Boom(cfg.control.pd), traj, tmp_path, duration=2.0,
                       install_signals=False).run()
    assert res.trip == "command_nan" and res.safety == "off"
    assert "boom" in res.timing["controller_error"]
    ev = [json.loads(x) for x in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert ev[0]["reason"] == "controller_exception" and ev[1]["reason"] == "command_nan"
    assert not bus.enabled and np.isfinite(bus.last_command).all()


def test_realtime_says_what_was_not_permitted(monkeypatch, tmp_path):
    import exowalk.hardware.realtime as L

    # a CPU lock of its own: a real-time loop running elsewhere on the machine holds the shared one
    monkeypatch.setattr(L, "LOCK_DIRS", (str(tmp_path),))

    def deny(*a, **k):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(L.os, "sched_setaffinity", deny)
    monkeypatch.setattr(L.os, "sched_setscheduler", deny)
    monkeypatch.setattr(L, "_libc", lambda: None)
    rt = L.Realtime(True, None, 80)
    rep = rt.apply()
    rt.undo()
    assert set(rep) == {"cpu_affinity", "sched_fifo", "mlockall", "timer_slack"}
    assert all(v.startswith("not permitted") for v in rep.values()), rep
    off = L.Realtime(False, None, 80).apply()
    assert all(v.startswith("off") for v in off.values())


def test_the_start_ramp_stretches_for_a_far_start_pose(tmp_path):
    cfg = _cfg(start_ramp=0.1)
    traj = synthetic_trajectory(5.2)
    d = np.array([0.5, 0.5, 0.5, 0.5, -0.2, -0.2])
    far = traj.q[0] + d  # half a radian away on hips and knees, inside the limits
    res = RealtimeLoop(cfg.hardware, MockBus(q0=far, inertia=0.1, damping=2.0), PDController(cfg.control.pd),
                       traj, tmp_path, duration=0.3, install_signals=False).run()
    v = np.array(cfg.hardware.safety.velocity_limit)
    expect = max(0.1, float(np.max(1.875 * np.abs(d) / (0.5 * v))))
    assert res.timing["start_ramp_s"] == pytest.approx(expect)
    d = read_log(tmp_path / "log.csv")
    ramp = d[d.phase != "gait"]
    assert (ramp[columns("dqd")].abs().to_numpy() <= 0.5 * v + 1e-9).all()


@pytest.mark.parametrize("clock", ["auto", "wall"])
def test_a_host_stall_pauses_the_sim_plant_and_trips_only_on_the_wall_clock(tmp_path, clock):
    """A 50 ms stall of the host (beyond the 20 ms watchdog): the sim plant pauses with the loop,
    so ``auto`` (its plant clock) rides through it with the session's time ticking one period a
    cycle, and counts the gap; ``wall`` (real drives' rule) trips loop_watchdog."""
    cfg = _cfg(start_ramp=0.2, timing_clock=clock)
    cfg.hardware.max_consecutive_overruns = 5
    cfg.hardware.safety.watchdog_periods = 20.0
    traj, _ = reference_trajectory(cfg)
    bus = open_backend("sim", cfg, q0=traj.q[0])

    def hook(loop, k):
        if k == 300:
            time.sleep(0.05)

    res, d, _ = _run(tmp_path, cfg, duration=0.6, bus=bus, traj=traj, hook=hook)
    tm = res.timing
    assert tm["wall_gap_max_ms"] >= 50.0 and tm["wall_gaps_over_watchdog"] >= 1
    if clock == "wall":
        assert tm["timing_clock"] == "wall" and res.trip == "loop_watchdog"
        return
    assert tm["timing_clock"] == "plant"
    assert res.safety == "ok" and res.trip == "none", tm["events"]
    assert np.allclose(d.t.to_numpy(), d.cycle.to_numpy() * cfg.hardware.period)  # no tick jumped over


def test_the_plant_clock_needs_a_plant_that_pauses(tmp_path):
    from exowalk.errors import ExowalkError

    cfg = _cfg(timing_clock="plant")
    with pytest.raises(ExowalkError) as e:
        _run(tmp_path, cfg)
    assert e.value.field == "hardware.timing_clock"
