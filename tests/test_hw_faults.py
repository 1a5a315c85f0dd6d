"""Fault drills from the config: each kind gives its documented outcome, on the ``sim``
backend (faked in the samples) and on the simulated CAN drives (injected into the drive), and
``events.jsonl`` records it."""

import json
import uuid

import pytest

from exowalk.config import ExowalkConfig
from exowalk.config.hardware import SimFault
from exowalk.control.pd import PDController
from exowalk.errors import ExowalkError
from exowalk.hardware.backends import open_backend
from exowalk.hardware.faults import KINDS, DrillBus, expected
from exowalk.hardware.loop import RealtimeLoop
from exowalk.hardware.supervisor import stale_limit
from synthetic import synthetic_trajectory

AT = 0.3  # [s] after enable: past the start ramp's first cycles, well before the run ends


def _cfg(backend: str, drills) -> ExowalkConfig:
    cfg = ExowalkConfig()
    hw = cfg.hardware
    if backend == "canopen":
        cfg.control.rate_hz = 250
        hw.period = 0.004
        hw.canopen.channel = f"exowalk-{uuid.uuid4().hex}"
        # a loaded test machine can starve the simulated drives' thread for 20 ms (the default
        # M = 4 at 4 ms); the drills work for any M
        hw.safety.max_stale_cycles = 8
    hw.realtime = False
    hw.canopen.heartbeat_ms = 10
    hw.canopen.heartbeat_timeout_ms = 60  # lost_heartbeat within 60 (sim) or 15 (CAN) cycles + 2
    hw.start_ramp = 0.1
    hw.stop_fade = 0.05
    # a loaded, shared test machine may delay the loop: no timing trips in these tests
    hw.max_consecutive_overruns = 100000
    hw.safety.watchdog_periods = 100000.0
    hw.safety.tracking_error_limit = [1.0] * 6  # the drills, not the tracking, are under test
    hw.sim_faults = [SimFault(**d) for d in drills]
    return cfg


def _run(tmp_path, backend, drills, duration=1.0):
    cfg = _cfg(backend, drills)
    traj = synthetic_trajectory(5.2, dt=cfg.hardware.period)
    bus = open_backend(backend, cfg, q0=traj.q[0])
    assert isinstance(bus, DrillBus)
    try:
        loop = RealtimeLoop(cfg.hardware, bus, PDController(cfg.control.pd), traj, tmp_path, duration=duration,
                            install_signals=False, stops="fade")  # the drill's run ends in a fade
        res = loop.run()
    finally:
        bus.close()
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    return cfg, res, events


def _outcome(events):
    out = [e for e in events if e.get("event") == "fault_drill_outcome"]
    assert len(out) == 1, events
    return out[0]


def _undisturbed(events) -> bool:
    """The drill started once, nothing tripped before it, and every outcome is on time."""
    start = [e for e in events if e.get("event") == "fault_drill"]
    if len(start) != 1:
        return False
    early = [e for e in events if "reason" in e and e.get("t", 0.0) < start[0].get("t", 0.0)]
    return not early and all(e.get("ok", True) for e in events)


def _cases():
    cases = [("drop_frames", 1)]
    for kind in KINDS:
        cases.append((kind, "M+1" if kind == "drop_frames" else 1))
    return cases


@pytest.mark.slow  # 18 closed-loop runs of 1 s (+ the stop)
@pytest.mark.parametrize("backend", ["sim", "canopen"])
@pytest.mark.parametrize("kind,count", _cases(), ids=lambda v: str(v))
def test_each_drill_gives_its_documented_outcome(tmp_path, backend, kind, count):
    if backend == "canopen":
        pytest.importorskip("canopen")
    m = stale_limit(_cfg(backend, []).hardware)
    n = m + 1 if count == "M+1" else count
    joint = "lkp"
    drill = [{"kind": kind, "joint": joint, "at_s": AT, "count": n}]
    expect, within = expected(kind, n, _cfg(backend, drill).hardware, m)
    for attempt in range(4 if backend == "canopen" else 1):
        # the virtual CAN bus is served by threads: on a loaded machine a frame beside the drill
        # can come late too (a late frame inside a drop streak refreshes the sample), or the
        # drives' thread is starved before the drill (an early stale_feedback or drive_lost: a
        # trip before the drill, so no drill at all). Then again.
        cfg, res, events = _run(tmp_path / str(attempt), backend, drill)
        if _undisturbed(events) and not (expect == "none" and res.trip != "none"):
            break
    start = [e for e in events if e.get("event") == "fault_drill"]
    assert len(start) == 1 and start[0]["expected"] == expect, events
    out = _outcome(events)
    assert out["got"] == expect, events
    # the virtual CAN bus is served by threads: on a loaded machine a frame beside the drill may
    # come late as well (one stale cycle more, a cycle earlier or later); the sim backend is exact
    slack = 1 if backend == "canopen" else 0
    assert out["ok"] or (slack and abs(out["latency_cycles"] - within) <= slack), out
    if expect == "none":
        assert res.safety == "ok" and res.trip == "none", res.timing["events"]
        return
    assert res.trip == expect
    if kind == "drop_frames":  # exactly the cycle of the (M+1)-th lost frame
        assert abs(out["latency_cycles"] - (m + 1)) <= slack, out
    else:
        assert 1 <= out["latency_cycles"] <= within + slack, out
    trips = [e for e in events if "reason" in e and e["reason"] == expect]
    assert trips and trips[0]["state"] in ("off", "damping")
    if kind != "estop_input":
        assert trips[0]["joint"] == joint
    assert res.safety == "off"  # the safe state, in the end (the e-stop damps first)


def test_a_drill_on_real_drives_is_refused(monkeypatch):
    from exowalk.hardware.faults import with_drills

    class Real:
        name = "ethercat"
        period = 0.001

    cfg = _cfg("sim", [{"kind": "silent", "joint": "lhp", "at_s": 1.0}])
    with pytest.raises(ExowalkError) as e:
        with_drills(Real(), cfg.hardware)
    assert e.value.field == "hardware.sim_faults"


def test_a_bad_drill_is_one_clear_error():
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        SimFault(kind="meteor", joint="lkp", at_s=1.0)
    with pytest.raises(ValidationError):
        SimFault(kind="silent", joint="lky", at_s=1.0)
