"""What the real-time loop asks of the OS, its clocks and its timing statistics.

:class:`Realtime` applies, when permitted, and later undoes, in this order:
``mlockall(MCL_CURRENT | MCL_FUTURE)`` (no page faults on the hot path; done while still
``SCHED_OTHER``: locking a few hundred MB takes tens of ms of CPU, which at FIFO priority
would starve the loop's CPU), a 1 ns timer slack, then the *CPU lock*, the calling thread
pinned to one CPU (``cpu``, default the last allowed) and every other thread of the process
moved off it, and ``SCHED_FIFO`` at ``priority`` for the loop (``priority - 10`` for a
``writer`` thread). ``report`` says, per feature, what was done or why it was not.

The CPU lock (:func:`cpu_lock`): one real-time loop per CPU on a machine. Two loops pinned to
one CPU at one FIFO priority stall each other, since a FIFO thread is never preempted by one
of its own priority: while one spins or computes the other's deadline passes (measured: a
second loop, or a ``--clock virtual`` run at FIFO, which never sleeps, gave 20-100 ms stalls
and ``loop_watchdog`` trips; see docs/hardware.md, "The stalls of issue 10"). The loop takes an
exclusive ``flock`` on ``/run/lock/exowalk-rt-cpu<N>.lock`` (released by the kernel when the
process ends, however it ends); a second loop finding it held neither pins nor takes FIFO
(``not taken: cpu N runs the real-time loop of process P``) and runs as an ordinary process.
:func:`os_report` states what the kernel does to a FIFO thread: the preemption model and the
RT bandwidth limit (``sched_rt_runtime_us`` of ``sched_rt_period_us``).

:class:`Quiet` holds the interpreter still during the loop: it collects once, freezes every
object alive then into the permanent generation (``gc.freeze``) and disables the automatic
collector (a generation-2 collection walks every container object: milliseconds); it sets the
GIL switch interval (``sys.setswitchinterval``) to ``switch_interval``. The loop calls
:meth:`Quiet.collect_young` in its idle time, so that cyclic garbage made during a long run
(exceptions, events) is still reclaimed, a generation-0 collection at a time (microseconds).
Every collection while it holds is timed through ``gc.callbacks`` (``collections``,
``longest_us``: timing.json ``gc_collections``, ``gc_longest_us``).

Clocks (``now_ns``, ``wait_until(deadline_ns, spin_ns)`` -> the time the wait ended): :class:`MonotonicClock` is
``CLOCK_MONOTONIC`` with a hybrid wait (sleep until ``spin`` before the deadline, busy-wait
the rest: the sleep's wake-up jitter is absorbed by the spin). :class:`VirtualClock` is a
simulated clock for tests and faster-than-real-time runs: waiting sets the time to the
deadline, so every cycle starts on time and the loop runs as fast as its work allows.

:class:`Histogram` counts a non-negative duration in 0.5 us bins up to 50 ms (the exact
maximum kept); ``summary_us`` gives count, mean, p50, p99, p99.9 and max in microseconds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import fcntl
import gc
import gzip
import math
import os
import sys
import tempfile
import threading
import time

import numpy as np

_PR_SET_TIMERSLACK = 29
_MCL_CURRENT, _MCL_FUTURE = 1, 2
FEATURES = ("cpu_affinity", "sched_fifo", "mlockall", "timer_slack")
LOCK_DIRS = ("/run/lock", tempfile.gettempdir())


def set_fifo(tid: int, priority: int) -> str:
    """SCHED_FIFO at ``priority`` for thread ``tid`` (0: the calling one), for the helper threads
    that serve the loop (the CAN bus's, the simulated drives'); what happened, in words."""
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as err:
        return f"not permitted: {err}"
    return f"SCHED_FIFO {priority}"


def cpu_lock(cpu: int, dirs=None) -> tuple[int | None, int | None]:
    """Take the real-time loop's lock of ``cpu``: ``(fd, None)`` when taken (held until
    :func:`cpu_unlock` or the process's end), ``(None, pid)`` when another process holds it
    (its pid, 0 if unknown), ``(None, None)`` when no lock file can be made."""
    for d in LOCK_DIRS if dirs is None else dirs:
        path = os.path.join(d, f"exowalk-rt-cpu{cpu}.lock")
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = int(os.pread(fd, 32, 0).decode().strip() or 0)
            except (OSError, ValueError):
                holder = 0
            os.close(fd)
            return None, holder
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd, None
    return None, None


def cpu_unlock(fd: int | None) -> None:
    if fd is not None:
        try:
            os.ftruncate(fd, 0)
        except OSError:
            pass
        os.close(fd)  # closing the last descriptor releases the flock


def _read(path: str) -> str:
    try:
        with open(path, "rb") as f:
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def preempt_model() -> str:
    """The kernel's preemption model in effect: ``none``, ``voluntary``, ``full``, ``lazy`` or
    ``rt``, and where that was read (debugfs, the command line, the kernel's config)."""
    cur = _read("/sys/kernel/debug/sched/preempt").split()
    for w in cur:
        if w.startswith("(") and w.endswith(")"):
            return f"{w[1:-1]} (debugfs)"
    if "PREEMPT_RT" in os.uname().version:
        return "rt (uname)"
    for arg in _read("/proc/cmdline").split():
        if arg.startswith("preempt="):
            return f"{arg.split('=', 1)[1]} (command line)"
    cfg = ""
    try:
        with gzip.open("/proc/config.gz", "rt") as f:
            cfg = f.read()
    except OSError:
        cfg = _read(f"/boot/config-{os.uname().release}")
    for model in ("NONE", "VOLUNTARY", "LAZY"):
        if f"CONFIG_PREEMPT_{model}=y" in cfg:
            return f"{model.lower()} (kernel config)"
    if "CONFIG_PREEMPT=y" in cfg:
        return "full (kernel config)"
    return "unknown"


def os_report() -> dict[str, str]:
    """What the kernel does to a SCHED_FIFO thread (module doc); strings for timing.json."""
    rt = _read("/proc/sys/kernel/sched_rt_runtime_us").strip()
    per = _read("/proc/sys/kernel/sched_rt_period_us").strip()
    model = preempt_model()
    if rt == "-1":
        thr = "off (sched_rt_runtime_us = -1)"
    elif rt and per:
        thr = (f"{rt} of {per} us: the FIFO tasks of a CPU are held once they have used {rt} us of a "
               f"{per} us period (a loop that sleeps part of each cycle never reaches it)")
    else:
        thr = "unknown"
    out = {"kernel": os.uname().release, "preempt": model, "rt_throttling": thr}
    if model.startswith(("none", "voluntary")):
        out["preempt"] += (": a task inside the kernel is not preempted for the loop before its next "
                           "preemption point (boot with preempt=full, or a PREEMPT_RT kernel)")
    return out


def _libc():
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


class Realtime:
    """Apply (and later undo) what Linux permits; ``report`` says what happened."""

    def __init__(self, enable: bool, cpu: int | None, priority: int, why_off: str = "hardware.realtime = false"):
        self.enable, self.cpu, self.priority, self.why_off = enable, cpu, priority, why_off
        self.report: dict[str, str] = {}
        self._affinity: set[int] | None = None
        self._sched = None
        self._locked = False
        self._moved: list[int] = []
        self._lock: int | None = None
        self.loop_cpu: int | None = None

    def apply(self, helpers: list[int] | None = None, processes: list[int] = ()) -> dict[str, str]:
        """Set up the calling thread; move the other threads (``helpers``: native ids, default
        all) and the helper ``processes`` (the log writer) off its CPU."""
        if not self.enable:
            self.report = {k: f"off ({self.why_off})" for k in FEATURES}
            return self.report
        libc = _libc()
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
        if self._pin(helpers, list(processes)):
            self._fifo()
        return self.report

    def _pin(self, helpers: list[int] | None, processes: list[int]) -> bool:
        """Pin to the loop's CPU once its lock is taken; False when FIFO must not be taken."""
        try:
            allowed = sorted(os.sched_getaffinity(0))
        except (OSError, AttributeError) as err:
            self.report["cpu_affinity"] = self.report["sched_fifo"] = f"not permitted: {err}"
            return False
        cpu = allowed[-1] if self.cpu is None else self.cpu
        self._lock, holder = cpu_lock(cpu)
        if self._lock is None and holder is not None:
            why = (f"not taken: cpu {cpu} runs the real-time loop of process {holder or '?'} "
                   "(two loops at one FIFO priority on one CPU stall each other)")
            self.report["cpu_affinity"] = self.report["sched_fifo"] = why
            return False
        try:
            self._affinity = set(allowed)
            os.sched_setaffinity(0, {cpu})
            self.loop_cpu = cpu
            self.report["cpu_affinity"] = f"cpu {cpu} (of {allowed})"
            others = set(allowed) - {cpu}
            if not others:
                return True
            if helpers is None:  # every other thread of the process (log writer, bus threads ...)
                me = threading.get_native_id()
                try:
                    helpers = [int(t) for t in os.listdir("/proc/self/task") if int(t) != me]
                except OSError:
                    helpers = []
            for tid in list(helpers) + processes:  # a process: its main thread, the one that works
                try:
                    os.sched_setaffinity(tid, others)
                    self._moved.append(tid)
                except OSError:
                    pass
        except (OSError, AttributeError) as err:
            self.report["cpu_affinity"] = f"not permitted: {err}"
        return True

    def _fifo(self) -> None:
        try:
            self._sched = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.report["sched_fifo"] = f"priority {self.priority}"
        except (OSError, AttributeError) as err:
            self._sched = None
            self.report["sched_fifo"] = f"not permitted: {err}"
            return

    def undo(self) -> None:
        """In reverse: the FIFO priorities first (munlockall at FIFO would hold the CPU), the
        affinities, the page lock, the CPU lock."""
        if self._sched is not None:
            try:
                os.sched_setscheduler(0, self._sched[0], self._sched[1])
            except OSError:
                pass
            self._sched = None
        if self._affinity is not None:
            for tid in [0] + self._moved:
                try:
                    os.sched_setaffinity(tid, self._affinity)
                except OSError:
                    pass  # a thread that has ended
            self._affinity = None
        libc = _libc()
        if self._locked and libc is not None:
            libc.munlockall()
            self._locked = False
        cpu_unlock(self._lock)
        self._lock = None


class Quiet:
    """No collector pauses and a short GIL switch interval while the loop runs (module doc)."""

    def __init__(self, switch_interval: float = 5e-5):
        self.switch_interval = switch_interval
        self._old_switch = sys.getswitchinterval()
        self._was_enabled = gc.isenabled()
        self.young_collections = 0
        self.collections = 0      # every collection while held still, seen by gc.callbacks
        self.longest_us = 0.0     # ... and the longest of them
        self._gc_t0 = 0

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_t0 = time.perf_counter_ns()
        else:
            self.collections += 1
            self.longest_us = max(self.longest_us, (time.perf_counter_ns() - self._gc_t0) * 1e-3)

    def __enter__(self) -> "Quiet":
        gc.collect()
        gc.freeze()  # everything alive now is left alone by every later collection
        gc.disable()
        sys.setswitchinterval(self.switch_interval)
        gc.callbacks.append(self._on_gc)
        return self

    def collect_young(self) -> None:
        """A generation-0 collection when its threshold is passed (call in idle time)."""
        if gc.get_count()[0] > gc.get_threshold()[0]:
            gc.collect(0)
            self.young_collections += 1

    def __exit__(self, *exc) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)
        sys.setswitchinterval(self._old_switch)
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()


class MonotonicClock:
    """``CLOCK_MONOTONIC``; the hybrid sleep-then-spin wait."""

    virtual = False

    def __init__(self):
        self.now_ns = time.monotonic_ns

    def wait_until(self, deadline: int, spin: int) -> int:
        """Wait for ``deadline`` [ns]; returns the time the wait ended (the cycle's start)."""
        mono = time.monotonic_ns
        rem = deadline - mono() - spin
        if rem > 0:
            time.sleep(rem * 1e-9)
        now = mono()
        while now < deadline:
            now = mono()
        return now


class VirtualClock:
    """Simulated time: ``wait_until`` jumps to the deadline; work takes no time."""

    virtual = True

    def __init__(self, start_ns: int = 0):
        self._t = int(start_ns)

    def now_ns(self) -> int:
        return self._t

    def wait_until(self, deadline: int, spin: int) -> int:
        if deadline > self._t:
            self._t = deadline
        return self._t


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
