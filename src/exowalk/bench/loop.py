"""The real-time loop's timing: ``exowalk run --backend sim`` at 1 kHz, idle and with the other
core busy.

Runs the controller (PD, and ARC when registered) on the MuJoCo plant stepped in real time
for 10 s (quick: 1.5 s), through the safety supervisor and the log, with the real-time
features Linux permits (``hardware.realtime``). The *loaded* run adds a subprocess spinning
at 100 % on a CPU other than the loop's (when there is one). Figures: start lateness
percentiles [us], overruns and skipped ticks, compute time [us].
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile


def _one(cfg, controller: str, seconds: float, busy: bool) -> dict:
    from exowalk.control.registry import make_controller
    from exowalk.hardware.backends import open_backend, reference_trajectory
    from exowalk.hardware.loop import RealtimeLoop

    traj, _ = reference_trajectory(cfg)
    ctrl = make_controller(controller, cfg, traj)
    bus = open_backend("sim", cfg)
    hog = None
    if busy:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        allowed = sorted(os.sched_getaffinity(0))
        loop_cpu = allowed[-1] if cfg.hardware.cpu is None else cfg.hardware.cpu
        others = [c for c in allowed if c != loop_cpu]
        if others:
            try:
                os.sched_setaffinity(hog.pid, {others[0]})
            except OSError:
                pass
    try:
        with tempfile.TemporaryDirectory() as tmp:
            res = RealtimeLoop(cfg.hardware, bus, ctrl, traj, tmp, duration=seconds, install_signals=False).run()
    finally:
        bus.close()
        if hog is not None:
            hog.kill()
            hog.wait()
    return res.timing


def platform_stalls(seconds: float, cpu: int | None = None, priority: int = 80) -> dict:
    """What the OS (or the VM) alone does to a real-time thread: a single Python thread, pinned and
    SCHED_FIFO when permitted (and when no real-time loop holds the CPU's lock), alternates 0.5 ms
    sleeps and 0.5 ms spins and records every gap
    > 50 us between two clock reads inside a spin (no GIL, no I/O, no other thread)."""
    import time

    from exowalk.hardware.realtime import cpu_lock, cpu_unlock

    allowed = sorted(os.sched_getaffinity(0))
    old_aff, old_sched = set(allowed), (os.sched_getscheduler(0), os.sched_getparam(0))
    cpu = allowed[-1] if cpu is None else cpu
    lock, holder = cpu_lock(cpu)  # never FIFO beside another real-time loop on its CPU
    try:
        os.sched_setaffinity(0, {cpu})
        if holder is None:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:
        pass
    gaps = []
    t_end = time.perf_counter_ns() + int(seconds * 1e9)
    try:
        while time.perf_counter_ns() < t_end:
            time.sleep(0.0005)
            last = time.perf_counter_ns()
            stop = last + 500_000
            while last < stop:
                now = time.perf_counter_ns()
                if now - last > 50_000:
                    gaps.append(now - last)
                last = now
    finally:
        try:
            os.sched_setscheduler(0, old_sched[0], old_sched[1])
            os.sched_setaffinity(0, old_aff)
        except OSError:
            pass
        cpu_unlock(lock)
    return {"platform_stalls_over_100us": sum(g > 100_000 for g in gaps),
            "platform_stall_us_max": round(max(gaps, default=0) / 1e3, 1)}


def _figures(out: dict, prefix: str, tm: dict) -> None:
    lat, cmp_ = tm["lateness_us"], tm["compute_us"]
    out[f"{prefix}lateness_us_p50"] = round(lat["p50"], 1)
    out[f"{prefix}lateness_us_p99"] = round(lat["p99"], 1)
    out[f"{prefix}lateness_us_p999"] = round(lat["p999"], 1)
    out[f"{prefix}lateness_us_max"] = round(lat["max"], 1)
    out[f"{prefix}overruns"] = tm["overruns"]
    out[f"{prefix}skipped_ticks"] = tm["skipped_ticks"]
    out[f"{prefix}compute_us_p50"] = round(cmp_["p50"], 1)
    out[f"{prefix}compute_us_p99"] = round(cmp_["p99"], 1)
    out[f"{prefix}cycles"] = tm["cycles"]
    out[f"{prefix}safety"] = tm["safety"] if tm["safety"] == "ok" else f"{tm['safety']} ({tm['trip']['reason']})"


def run(quick: bool = False) -> dict:
    """``loop_*``: PD (stable on the default plant) idle; ``loop_loaded_*``: PD with the other core
    busy; ``loop_arc_*``: ARC idle (it ends early if the supervisor trips it); the platform's own
    stalls for scale."""
    from exowalk.config import ExowalkConfig
    from exowalk.control.registry import names

    cfg = ExowalkConfig()
    cfg.hardware.start_ramp = 0.5
    cfg.hardware.stop_fade = 0.2
    cfg.hardware.hold_time = 0.0  # the figures are the walk's; the stop adds a few seconds
    seconds = 1.5 if quick else 10.0
    out: dict = {"loop_seconds_s": seconds}
    runs = [("loop_", "pd", False), ("loop_loaded_", "pd", True)]
    if "arc" in names():
        runs.append(("loop_arc_", "arc", False))
    for prefix, controller, busy in runs:
        tm = _one(cfg, controller, seconds, busy)
        _figures(out, prefix, tm)
        if prefix == "loop_":
            out["loop_realtime"] = "; ".join(f"{k}: {v}" for k, v in tm["realtime"].items())
    out.update({f"loop_{k}": v for k, v in platform_stalls(1.0 if quick else 5.0).items()})
    return out
