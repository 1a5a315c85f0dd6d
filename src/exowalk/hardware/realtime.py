"""What the real-time loop asks of the OS, its clocks and its timing statistics.

:class:`Realtime` applies, when permitted, and later undoes: the calling thread pinned to one
CPU (``cpu``, default the last allowed) and every other thread of the process moved off it;
``SCHED_FIFO`` at ``priority`` for the loop (and ``priority - 10`` for the log writer: a writer
preempted while it holds the GIL would make the loop wait, a priority inversion);
``mlockall(MCL_CURRENT | MCL_FUTURE)`` (no page faults on the hot path); a 1 ns timer slack.
``report`` says, per feature, what was done or why it was not.

:class:`Quiet` holds the interpreter still during the loop: it collects once, freezes every
object alive then into the permanent generation (``gc.freeze``) and disables the automatic
collector (a generation-2 collection walks every container object: milliseconds); it sets the
GIL switch interval (``sys.setswitchinterval``) to ``switch_interval``. The loop calls
:meth:`Quiet.collect_young` in its idle time, so that cyclic garbage made during a long run
(exceptions, events) is still reclaimed, a generation-0 collection at a time (microseconds).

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
import gc
import math
import os
import sys
import threading
import time

import numpy as np

_PR_SET_TIMERSLACK = 29
_MCL_CURRENT, _MCL_FUTURE = 1, 2
FEATURES = ("cpu_affinity", "sched_fifo", "mlockall", "timer_slack")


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
        self._affinity: set[int] | None = None
        self._sched = None
        self._writer: int | None = None
        self._locked = False
        self._moved: list[int] = []

    def apply(self, helpers: list[int] | None = None, writer: int | None = None,
              processes: list[int] = ()) -> dict[str, str]:
        """Set up the calling thread; move the other threads (``helpers``: native ids, default
        all) and the helper ``processes`` (the log writer) off its CPU; ``writer`` (a native
        thread id) runs FIFO ten levels lower."""
        if not self.enable:
            self.report = {k: "off (hardware.realtime = false)" for k in FEATURES}
            return self.report
        self._pin(helpers, list(processes))
        self._fifo(writer)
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
        return self.report

    def _pin(self, helpers: list[int] | None, processes: list[int]) -> None:
        try:
            allowed = sorted(os.sched_getaffinity(0))
            cpu = allowed[-1] if self.cpu is None else self.cpu
            self._affinity = set(allowed)
            os.sched_setaffinity(0, {cpu})
            self.report["cpu_affinity"] = f"cpu {cpu} (of {allowed})"
            others = set(allowed) - {cpu}
            if not others:
                return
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

    def _fifo(self, writer: int | None) -> None:
        try:
            self._sched = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.report["sched_fifo"] = f"priority {self.priority}"
        except (OSError, AttributeError) as err:
            self._sched = None
            self.report["sched_fifo"] = f"not permitted: {err}"
            return
        if writer is not None:
            low = max(1, self.priority - 10)
            try:
                os.sched_setscheduler(writer, os.SCHED_FIFO, os.sched_param(low))
                self._writer = writer
                self.report["sched_fifo"] += f", log writer {low}"
            except OSError:
                pass

    def undo(self) -> None:
        libc = _libc()
        if self._writer is not None:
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


class Quiet:
    """No collector pauses and a short GIL switch interval while the loop runs (module doc)."""

    def __init__(self, switch_interval: float = 5e-5):
        self.switch_interval = switch_interval
        self._old_switch = sys.getswitchinterval()
        self._was_enabled = gc.isenabled()
        self.young_collections = 0

    def __enter__(self) -> "Quiet":
        gc.collect()
        gc.freeze()  # everything alive now is left alone by every later collection
        gc.disable()
        sys.setswitchinterval(self.switch_interval)
        return self

    def collect_young(self) -> None:
        """A generation-0 collection when its threshold is passed (call in idle time)."""
        if gc.get_count()[0] > gc.get_threshold()[0]:
            gc.collect(0)
            self.young_collections += 1

    def __exit__(self, *exc) -> None:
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
