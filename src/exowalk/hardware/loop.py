"""The fixed-period real-time loop: plan -> controller -> supervisor -> bus, on wall-clock time.

Cycle ``k`` has the deadline ``t0 + k_grid * period`` on ``CLOCK_MONOTONIC`` (absolute
deadlines: no drift). The loop sleeps until ``spin`` seconds before the deadline and
busy-waits the rest (a hybrid wait: the sleep's wake-up jitter is absorbed by the spin). Per
cycle it records the start *lateness* (start - deadline) and the *compute* time (start to the
end of ``bus.write``). A cycle whose work ends after the next deadline is an *overrun*;
missed deadlines are skipped (the grid is kept, ``skipped`` counts them) and the configured
policy acts:

- ``count``: only count it;
- ``hold``: the next cycle does not call the controller and re-sends the last command
  (through the supervisor), so the loop catches up;
- ``fade``: start the stop fade;
- ``stop``: trip the supervisor (OVERRUN -> DAMPING).

Whatever the policy, more than ``max_consecutive_overruns`` overruns in a row trip the
supervisor.

Phases (column ``phase``): ``ramp`` -- for ``start_ramp`` seconds (longer if needed, so that
its peak speed ``1.875 |delta_j| / T`` is at most half of each joint's velocity limit) the
reference goes from the pose measured at the first cycle to the gait's first pose along the
quintic ``s = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at both ends), the
gait clock held at 0; ``gait`` -- the planned trajectory, gait time ``t - start_ramp``; ``fade`` -- the
controller's torque scaled by ``1 - s(u)`` over ``stop_fade`` seconds (on the end of
``duration``, SIGINT/SIGTERM, a ``q`` key or the ``fade`` overrun policy); ``done``.
A second SIGINT, SIGUSR1 or the space/``e`` key is an e-stop.

When permitted, the loop thread is pinned to one CPU (``cpu``, default the last allowed),
runs under ``SCHED_FIFO`` at ``priority``, locks memory (``mlockall``) and asks for a 1 ns
timer slack; each is reported (``realtime`` in timing.json) as done or not permitted, and
undone at the end.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware.bus import JointBus, JointState
from exowalk.hardware.log import CycleLog
from exowalk.hardware.supervisor import SafetyState, Supervisor, Trip, check_reference
from exowalk.joints import JOINTS, N_JOINTS, columns
from exowalk.reference import JointTrajectory, Reference

PHASES = ["ramp", "gait", "fade", "done"]
RAMP, GAIT, FADE, DONE = range(4)
SAFETY_NAMES = [s.name.lower() for s in SafetyState]
TRIP_NAMES = [t.name.lower() for t in Trip]

LOG_COLUMNS = (
    ["cycle", "wall_time", "t", "t_gait", "lateness_us", "compute_us", "overrun", "phase", "safety",
     "trip", "trip_joint", "trip_value", "trip_limit", "fired", "sat_mask", "soft_mask"]
    + columns("q") + columns("dq") + columns("qd") + columns("dqd") + columns("tau_cmd") + columns("tau")
)
LOG_FORMATS = {"cycle": "%d", "wall_time": "%.6f", "t": "%.6f", "t_gait": "%.6f", "lateness_us": "%.2f",
               "compute_us": "%.2f", "overrun": "%d", "fired": "%d", "sat_mask": "%d",
               "soft_mask": "%d"}
LOG_NAMES = {"phase": PHASES, "safety": SAFETY_NAMES, "trip": TRIP_NAMES, "trip_joint": list(JOINTS)}

# -- real-time setup ------------------------------------------------------------------------
_PR_SET_TIMERSLACK = 29
_MCL_CURRENT, _MCL_FUTURE = 1, 2


def _libc():
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


class Realtime:
    """Apply (and later undo) what Linux permits; ``report`` says what happened."""

    def __init__(self, enable: bool, cpu: int | None, priority: int):
        self.enable, self.cpu, self.priority = enable, cpu, priority
        self.report: dict[str, str] = {}
        self._affinity = None
        self._sched = None
        self._locked = False
        self._moved: list[int] = []

    def apply(self, helpers: list[int] | None = None, writer: int | None = None) -> dict[str, str]:
        """Set up the calling thread; move the other threads (``helpers``: native ids, default all) off its CPU."""
        if not self.enable:
            self.report = {k: "off (hardware.realtime = false)" for k in
                           ("cpu_affinity", "sched_fifo", "mlockall", "timer_slack")}
            return self.report
        libc = _libc()
        try:
            allowed = sorted(os.sched_getaffinity(0))
            cpu = allowed[-1] if self.cpu is None else self.cpu
            self._affinity = set(allowed)
            os.sched_setaffinity(0, {cpu})
            self.report["cpu_affinity"] = f"cpu {cpu} (of {allowed})"
            others = set(allowed) - {cpu}
            if others:
                if helpers is None:  # every other thread of the process (log writer, bus threads ...)
                    me = threading.get_native_id()
                    try:
                        helpers = [int(t) for t in os.listdir("/proc/self/task") if int(t) != me]
                    except OSError:
                        helpers = []
                for tid in helpers:
                    try:
                        os.sched_setaffinity(tid, others)
                        self._moved.append(tid)
                    except OSError:
                        pass
        except (OSError, AttributeError) as err:
            self.report["cpu_affinity"] = f"not permitted: {err}"
        try:
            self._sched = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.report["sched_fifo"] = f"priority {self.priority}"
            if writer is not None:
                # The log writer holds the GIL in short bursts; preempted by ordinary processes it
                # would make the loop wait for the GIL (priority inversion), so it runs FIFO too, lower.
                try:
                    os.sched_setscheduler(writer, os.SCHED_FIFO, os.sched_param(max(1, self.priority - 10)))
                    self._writer = writer
                    self.report["sched_fifo"] += f", log writer {max(1, self.priority - 10)}"
                except OSError:
                    pass
        except (OSError, AttributeError) as err:
            self._sched = None
            self.report["sched_fifo"] = f"not permitted: {err}"
        if libc is not None and libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            self._locked = True
            self.report["mlockall"] = "current and future pages locked"
        else:
            e = ctypes.get_errno() if libc is not None else 0
            self.report["mlockall"] = f"not permitted: {os.strerror(e) if e else 'no libc'}"
        if libc is not None and libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0:
            self.report["timer_slack"] = "1 ns"
        else:
            self.report["timer_slack"] = "not permitted"
        return self.report

    def undo(self) -> None:
        libc = _libc()
        if getattr(self, "_writer", None) is not None:
            try:
                os.sched_setscheduler(self._writer, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass
        if self._locked and libc is not None:
            libc.munlockall()
        if self._sched is not None:
            try:
                os.sched_setscheduler(0, self._sched[0], self._sched[1])
            except OSError:
                pass
        if self._affinity is not None:
            for tid in [0] + self._moved:
                try:
                    os.sched_setaffinity(tid, self._affinity)
                except OSError:
                    pass  # a thread that has ended


# -- statistics -------------------------------------------------------------------------------
class Histogram:
    """Counts of a non-negative duration in 0.5 us bins up to 50 ms (exact max kept)."""

    BIN = 0.5e-6

    def __init__(self, top: float = 0.05):
        self.counts = np.zeros(int(top / self.BIN) + 1, dtype=np.int64)
        self.n = 0
        self.max = 0.0
        self.total = 0.0

    def add(self, x: float) -> None:
        i = int(x / self.BIN) if x > 0.0 else 0
        self.counts[i if i < self.counts.size else -1] += 1
        self.n += 1
        self.total += x
        if x > self.max:
            self.max = x

    def quantile(self, p: float) -> float:
        if self.n == 0:
            return float("nan")
        k = int(np.searchsorted(np.cumsum(self.counts), math.ceil(p * self.n)))
        return min((k + 1) * self.BIN, self.max)

    def summary_us(self) -> dict:
        if self.n == 0:
            return {"count": 0}
        return {"count": self.n, "mean": 1e6 * self.total / self.n, "p50": 1e6 * self.quantile(0.5),
                "p99": 1e6 * self.quantile(0.99), "p999": 1e6 * self.quantile(0.999), "max": 1e6 * self.max}


RAMP_PEAK = 1.875  # max ds/du of the quintic: the ramp's peak speed is RAMP_PEAK |delta| / T


def smoothstep(u: float) -> tuple[float, float, float]:
    """Quintic s(u) = 10u^3 - 15u^4 + 6u^5 and its first two derivatives, u clipped to [0, 1]."""
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


@dataclass
class LoopResult:
    timing: dict
    cycles: int
    stop_reason: str
    safety: str
    trip: str
    events: list = field(default_factory=list)


class RealtimeLoop:
    """Runs ``controller`` on ``bus`` along ``trajectory`` until the run ends (see module doc)."""

    def __init__(self, cfg: HardwareConfig, bus: JointBus, controller, trajectory: JointTrajectory,
                 out_dir: str | Path, duration: float | None = None, supervisor: Supervisor | None = None,
                 install_signals: bool = True, estop_key: bool = False, hook=None):
        self.cfg = cfg
        self.bus = bus
        self.controller = controller
        self.traj = trajectory
        self.out = Path(out_dir)
        self.duration = duration
        self.sup = supervisor or Supervisor(cfg)
        self.install_signals = install_signals
        self.estop_key = estop_key
        self.hook = hook  # hook(loop, k) called each cycle before the bus read (tests inject faults)
        self.stop_request = False
        self.controller_error = ""
        self._sigint_count = 0
        self.stop_reason = ""

    # -- signals and keys -------------------------------------------------------------------
    def request_stop(self, reason: str = "stop requested") -> None:
        if not self.stop_request:
            self.stop_reason = reason
        self.stop_request = True

    def _on_signal(self, signum, frame) -> None:
        if signum == signal.SIGUSR1:
            self.sup.request_estop()
            return
        if signum == signal.SIGINT:
            self._sigint_count += 1
            if self._sigint_count > 1:
                self.sup.request_estop()
                return
        self.request_stop(signal.Signals(signum).name)

    def _key_reader(self, stop: threading.Event) -> None:
        import select
        import termios
        import tty

        fd = sys.stdin.fileno()
        old = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            while not stop.is_set():
                r, _, _ = select.select([fd], [], [], 0.1)
                if r:
                    ch = os.read(fd, 1)
                    if ch in (b" ", b"e", b"E"):
                        self.sup.request_estop()
                    elif ch in (b"q", b"Q"):
                        self.request_stop("key q")
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, old)

    # -- the run ----------------------------------------------------------------------------
    def run(self) -> LoopResult:
        cfg, bus, sup, ctrl = self.cfg, self.bus, self.sup, self.controller
        warnings = check_reference(self.traj, cfg)
        self.out.mkdir(parents=True, exist_ok=True)
        period = cfg.period
        P = int(round(period * 1e9))
        spin = int(cfg.spin * 1e9)
        ramp_T, fade_T = cfg.start_ramp, cfg.stop_fade
        v_lim = np.array(cfg.safety.velocity_limit)
        self.ramp_time = ramp_T
        log = CycleLog(self.out / "log.csv", LOG_COLUMNS, formats=LOG_FORMATS, names=LOG_NAMES,
                       capacity=cfg.log_buffer, flush=cfg.log_flush, events_path=self.out / "events.jsonl")
        ix = log.index
        cq, cdq, cqd, cdqd = ix["q_lhp"], ix["dq_lhp"], ix["qd_lhp"], ix["dqd_lhp"]
        ctc, ct = ix["tau_cmd_lhp"], ix["tau_lhp"]
        n = N_JOINTS
        meas = JointState()
        ref = Reference()
        gait0 = Reference()
        self.traj.sample_into(0.0, gait0)
        tau_cmd = np.zeros(n)
        last_cmd = np.zeros(n)
        q0 = np.zeros(n)
        delta = np.zeros(n)
        lat_h, cmp_h = Histogram(), Histogram()
        overruns = skipped = max_consec = consec = 0
        old_handlers = {}
        if self.install_signals and threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1):
                old_handlers[s] = signal.signal(s, self._on_signal)
        key_stop = threading.Event()
        key_thread = None
        if self.estop_key and sys.stdin.isatty():
            key_thread = threading.Thread(target=self._key_reader, args=(key_stop,), daemon=True)
            key_thread.start()
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(5e-5)
        gc_was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()  # no collector pauses inside the loop: everything alive now is left alone
        gc.disable()
        rt = Realtime(cfg.realtime, cfg.cpu, cfg.priority)
        rt_report = rt.apply(writer=log._thread.native_id)
        phase = RAMP if ramp_T > 0 else GAIT
        fade_start = 0.0
        hold_next = False
        prev_overrun = False
        done_cycles = 0
        qs_sent = False
        k = 0
        grid = 0
        n_events = 0
        judge = getattr(bus, "judge", None)
        t_end = self.duration if self.duration is not None else math.inf
        perf = time.perf_counter_ns
        mono = time.monotonic_ns
        wall = time.time
        try:
            # warm-up outside the clock: a first call may compile or allocate (then forget it)
            bus.read(meas)
            if np.isfinite(meas.q).all() and np.isfinite(meas.dq).all():
                try:
                    ctrl.step(0.0, meas.q, meas.dq, gait0)
                except Exception:
                    pass  # the loop's own call will meet it again and trip COMMAND_NAN
            ctrl.reset()
            bus.enable()
            sup.armed = True
            t0 = mono() + 2 * P
            deadline = t0
            while True:
                # -- wait for the deadline: sleep, then spin
                now = mono()
                rem = deadline - now - spin
                if rem > 0:
                    time.sleep(rem * 1e-9)
                while mono() < deadline:
                    pass
                start_ns = mono()
                start_wall = wall()
                c0 = perf()
                lateness = (start_ns - deadline) * 1e-9
                t = grid * period
                if self.hook is not None:
                    self.hook(self, k)
                bus.read(meas)
                if k == 0:
                    q0[:] = meas.q if np.isfinite(meas.q).all() else gait0.q
                    np.subtract(gait0.q, q0, out=delta)
                    if ramp_T > 0:  # long enough that the ramp needs at most half of each velocity limit
                        ramp_T = max(ramp_T, float(np.max(RAMP_PEAK * np.abs(delta) / (0.5 * v_lim))))
                        self.ramp_time = ramp_T
                # -- phase and reference
                if phase != DONE and phase != FADE:
                    if self.stop_request or t >= t_end:
                        if t >= t_end and not self.stop_request:
                            self.stop_reason = "duration reached"
                        phase, fade_start = FADE, t
                        sup.check_tracking = False
                if t < ramp_T:  # the reference follows time, whatever the phase label
                    s, ds, dds = smoothstep(t / ramp_T)
                    np.multiply(delta, s, out=ref.q)
                    ref.q += q0
                    np.multiply(delta, ds / ramp_T, out=ref.dq)
                    np.multiply(delta, dds / (ramp_T * ramp_T), out=ref.ddq)
                    ref.t = 0.0
                    ref.phase = -1.0  # no gait phase during the ramp
                    t_gait = 0.0
                else:
                    if phase == RAMP:
                        phase = GAIT
                    t_gait = t - ramp_T
                    self.traj.sample_into(t_gait, ref)
                # -- controller (or hold)
                if hold_next:
                    tau_cmd[:] = last_cmd
                    hold_next = False
                else:
                    try:
                        tau_cmd[:] = ctrl.step(t_gait, meas.q, meas.dq, ref)
                    except Exception as err:  # a crashing controller is a fault, not a crash of the loop
                        tau_cmd[:] = np.nan  # -> COMMAND_NAN: the supervisor damps, then switches off
                        if not self.controller_error:
                            self.controller_error = f"{type(err).__name__}: {err}"
                            log.event({"cycle": k, "t": t, "reason": "controller_exception",
                                       "detail": self.controller_error, "wall_time": start_wall})
                    last_cmd[:] = tau_cmd
                if phase == FADE:
                    f = 1.0 - smoothstep((t - fade_start) / fade_T)[0] if fade_T > 0 else 0.0
                    if f <= 1e-9:
                        f = 0.0
                        phase = DONE
                    tau_cmd *= f
                elif phase == DONE:
                    tau_cmd[:] = 0.0
                tau = sup.step(k, t, start_ns * 1e-9, prev_overrun, meas, ref, tau_cmd)
                if judge is not None:  # fault drills (exowalk.hardware.faults): log their outcomes
                    judge(k, t, sup, log.event)
                if sup.wants_quick_stop and not qs_sent:
                    bus.quick_stop()
                    qs_sent = True
                bus.write(tau)
                c1 = perf()
                compute = (c1 - c0) * 1e-9
                end_ns = start_ns + (c1 - c0)
                overrun = end_ns > deadline + P
                # -- log
                row = log.row()
                if row is not None:
                    row[0] = k
                    row[1] = start_wall
                    row[2] = t
                    row[3] = t_gait
                    row[4] = lateness * 1e6
                    row[5] = compute * 1e6
                    row[6] = overrun
                    row[7] = phase
                    row[8] = sup.state
                    row[9] = sup.trip
                    row[10] = sup.trip_joint
                    row[11] = sup.trip_value
                    row[12] = sup.trip_limit
                    row[13] = sup.fired
                    row[14] = sup.sat_mask
                    row[15] = sup.soft_mask
                    row[cq:cq + n] = meas.q
                    row[cdq:cdq + n] = meas.dq
                    row[cqd:cqd + n] = ref.q
                    row[cdqd:cdqd + n] = ref.dq
                    row[ctc:ctc + n] = tau_cmd
                    row[ct:ct + n] = tau
                    log.commit()
                if len(sup.events) > n_events:
                    for ev in sup.events[n_events:]:
                        log.event(ev.__dict__ | {"wall_time": start_wall})
                    n_events = len(sup.events)
                lat_h.add(lateness)
                cmp_h.add(compute)
                # -- overruns
                if overrun:
                    overruns += 1
                    consec += 1
                    max_consec = max(max_consec, consec)
                    pol = cfg.overrun_policy
                    if pol == "hold":
                        hold_next = True
                    elif pol == "fade" and phase in (RAMP, GAIT):
                        phase, fade_start = FADE, t
                        sup.check_tracking = False
                        self.stop_reason = self.stop_reason or "overrun (policy fade)"
                    elif pol == "stop":
                        sup.request_overrun_trip()
                else:
                    consec = 0
                prev_overrun = overrun
                k += 1
                grid += 1
                deadline += P
                now = mono()
                if now > deadline:
                    miss = (now - deadline) // P + 1
                    skipped += miss
                    grid += miss
                    deadline += miss * P
                # -- end of the run
                if (phase == DONE and sup.state != SafetyState.DAMPING) or sup.state == SafetyState.OFF:
                    done_cycles += 1
                    if done_cycles > 10:
                        if sup.state == SafetyState.OFF and not self.stop_reason:
                            self.stop_reason = f"safety trip: {sup.trip.name.lower()}"
                        break
                log.invite(max(0.0, (deadline - mono() - spin - 100_000) * 1e-9))
        finally:
            rt.undo()
            sys.setswitchinterval(old_switch)
            if gc_was_enabled:
                gc.enable()
            gc.unfreeze()
            try:
                bus.disable()
            finally:
                key_stop.set()
                if key_thread is not None:
                    key_thread.join(0.5)  # it restores the terminal
                for s, h in old_handlers.items():
                    signal.signal(s, h)
                log.close()
        timing = {
            "backend": getattr(bus, "name", "?"),
            "controller": getattr(ctrl, "name", "?"),
            "period_s": period,
            "cycles": k,
            "lateness_us": lat_h.summary_us(),
            "compute_us": cmp_h.summary_us(),
            "overruns": overruns,
            "max_consecutive_overruns": max_consec,
            "skipped_ticks": skipped,
            "overrun_policy": cfg.overrun_policy,
            "log_rows_dropped": log.dropped,
            "realtime": rt_report,
            "stop_reason": self.stop_reason,
            "safety": sup.state.name.lower(),
            "trip": {"reason": sup.trip.name.lower(), "joint": JOINTS[sup.trip_joint] if sup.trip_joint >= 0 else "",
                     "value": sup.trip_value, "limit": sup.trip_limit},
            "events": [e.__dict__ for e in sup.events],
            "controller_error": self.controller_error,
            "warnings": warnings,
            "start_ramp_s": self.ramp_time,
        }
        (self.out / "timing.json").write_text(json.dumps(timing, indent=2, default=float) + "\n")
        return LoopResult(timing, k, self.stop_reason, sup.state.name.lower(), sup.trip.name.lower(),
                          list(sup.events))
