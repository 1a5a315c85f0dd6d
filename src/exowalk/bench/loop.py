"""The real-time loop's timing: ``exowalk run --backend sim`` at 1 kHz, idle and with the other
core busy, and with the live view.

Runs the controller (PD, and ARC when registered) on the MuJoCo plant stepped in real time
for 10 s (quick: 1.5 s), through the safety supervisor and the log, with the real-time
features Linux permits (``hardware.realtime``). The *loaded* run adds a subprocess spinning
at 100 % on a CPU other than the loop's (when there is one). Figures: start lateness
percentiles [us], overruns and skipped ticks, compute time [us].

The *live* pair (``loop_live_*``, :func:`live_pair`) is one PD session of 60 s (quick: 3 s) run
twice, side by side: without the live view, then with it (``exowalk run --live``: the
publisher of :mod:`exowalk.hardware.live` at ``hardware.live.rate_hz``) and a client of
Foxglove's protocol connected and subscribed to ``/joint_states`` (a process of its own, off
the loop's CPU, at nice +10: on this machine, where a tablet would be elsewhere). Figures: the
lateness of each, their p99 ratio (target: within 10 %), and the rate the client received
(``loop_live_client_hz``: its messages over the span of their stamps; target >= 45 of 50 Hz).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import tempfile


def _one(cfg, controller: str, seconds: float, busy: bool, telemetry=None) -> dict:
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
            res = RealtimeLoop(cfg.hardware, bus, ctrl, traj, tmp, duration=seconds, install_signals=False,
                               telemetry=telemetry).run()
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


CLIENT = r"""
import json, os, struct, sys, time
from websockets.sync.client import connect
url, cpu = sys.argv[1], int(sys.argv[2])
try:
    others = set(os.sched_getaffinity(0)) - {cpu}
    if others:
        os.sched_setaffinity(0, others)
    os.nice(10)
except OSError:
    pass
stamps = []
with connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=30) as ws:
    json.loads(ws.recv(timeout=30))  # serverInfo
    print("connected", flush=True)
    chan = None
    while chan is None:
        m = ws.recv()
        if isinstance(m, str):
            msg = json.loads(m)
            for c in msg.get("channels", []) if msg["op"] == "advertise" else []:
                if c["topic"] == "/joint_states":
                    chan = c["id"]
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": chan}]}))
    try:
        while True:
            m = ws.recv()
            if isinstance(m, bytes) and m[0] == 1:
                stamps.append(struct.unpack_from("<Q", m, 5)[0])
    except Exception:  # the server stopped with the session
        pass
print(json.dumps({"n": len(stamps), "first_ns": stamps[0] if stamps else 0, "last_ns": stamps[-1] if stamps else 0}))
"""


def live_pair(cfg, seconds: float) -> dict:
    """``loop_live_*``: the same PD session without and with the live view and a client (module doc)."""
    from exowalk.hardware.live import LiveView, missing_extra

    if missing_extra() is not None or importlib.util.find_spec("websockets") is None:
        return {"loop_live": "not run: needs the live extra (pip install 'exowalk[live]')"}
    from exowalk.hardware.loop import LOG_NAMES

    out: dict = {"loop_live_seconds_s": seconds, "loop_live_rate_hz": cfg.hardware.live.rate_hz}
    off = _one(cfg, "pd", seconds, False)
    live_cfg = cfg.hardware.live.model_copy(update={"port": 0})
    allowed = sorted(os.sched_getaffinity(0))
    cpu = allowed[-1] if cfg.hardware.cpu is None else cfg.hardware.cpu
    view = LiveView(live_cfg, limits=cfg.hardware.safety.torque_limit, names=LOG_NAMES, cpu=cpu).open()
    client = subprocess.Popen([sys.executable, "-c", CLIENT, view.url, str(cpu)], stdout=subprocess.PIPE, text=True)
    try:
        client.stdout.readline()  # connected: it subscribes as soon as the loop's set-up advertises the topics
        on = _one(cfg, "pd", seconds, False, telemetry=view)  # the loop closes the view: the client's connection ends
        got = json.loads(client.stdout.readline() or "{}")
        client.wait(30)
    finally:
        view.close()
        if client.poll() is None:
            client.kill()
            client.wait()
    _figures(out, "loop_live_off_", off)
    _figures(out, "loop_live_on_", on)
    out["loop_live_p99_ratio"] = round(on["lateness_us"]["p99"] / off["lateness_us"]["p99"], 3)
    n, span = got.get("n", 0), (got.get("last_ns", 0) - got.get("first_ns", 0)) * 1e-9
    out["loop_live_client_messages"] = n
    out["loop_live_published"] = view.published
    out["loop_live_client_hz"] = round((n - 1) / span, 2) if n > 1 and span > 0 else 0.0
    return out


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
    out.update(live_pair(cfg, 3.0 if quick else 60.0))
    return out
