"""Where a late cycle's time went: the loop thread's own scheduler accounting, read around it.

The kernel keeps, per thread, ``/proc/thread-self/schedstat``: the time it has *run* and the
time it has *waited* runnable on a run queue (``run_delay``), in ns. :class:`StallAccount` reads
that small file right before the wait (one ``pread``, a few µs) and, for a cycle that starts
more than ``threshold`` late, once more after it. The window from that read to the cycle's
start (``window_us``) holds nothing of the loop's own but the sleep and the spin that end at
the deadline (the collector, the log and every chore run before it); its time splits into

- ``ran_us``      the loop was the CPU's current thread: its spin (``spin``, 200 µs), and
                  whatever the CPU did meanwhile in its name: on the kernels this was written
                  on interrupts and softirqs are charged to the thread they interrupt (no
                  ``CONFIG_IRQ_TIME_ACCOUNTING``), and so is a vCPU's time in the host that is
                  not booked as steal. ``ran_us`` beyond the spin is thus taken *from* the loop,
                  not spent by it. (The counter of a running thread is brought up to date at
                  its ticks and switches: ±1 tick, 4 ms at HZ = 250, on a thread that spins.)
- ``waited_us``   runnable, not run: something the guest kernel ran instead (a task of higher
                  or equal FIFO priority on its CPU, the RT bandwidth limit, a task inside a
                  non-preemptible kernel section, or the vCPU taken between wake-up and switch);
- ``asleep_us``   the rest, neither run nor runnable in the guest's books: asleep past its
                  deadline (the timer's wake-up came late), or the vCPU held by the host while
                  the loop ran (steal is left out of a thread's run time); on a quiet CPU both
                  are the CPU itself not running.

``kind`` names the largest part (``ran``, ``waited``, ``asleep``). The host's share is seen
from inside as *steal* time (``/proc/stat``, per CPU, booked at the next tick, in 10 ms
units): ``steal_ms`` is the loop CPU's steal from a sample taken at most ``STEAL_EVERY`` cycles
before the late cycle to ``STEAL_AFTER`` cycles after it. :meth:`summary` also gives the loop
thread's context switches and page faults over the run (``getrusage(RUSAGE_THREAD)``) and the
steal of every CPU over the run.
"""

from __future__ import annotations

import os
import resource
import time

STEAL_EVERY = 50   # cycles between two steal samples
STEAL_AFTER = 10   # cycles after a late cycle before its steal is read (the next ticks book it)
KEEP = 200         # late cycles kept in full


def _steal_ns(raw: bytes) -> dict[int, int]:
    """Steal per CPU [ns] from /proc/stat (its 8th field, in USER_HZ = 100 ticks)."""
    out = {}
    for line in raw.split(b"\n"):
        if line.startswith(b"cpu") and line[3:4].isdigit():
            f = line.split()
            out[int(f[0][3:])] = int(f[8]) * 10_000_000 if len(f) > 8 else 0
    return out


def _schedstat(raw: bytes) -> tuple[int, int]:
    f = raw.split()
    return int(f[0]), int(f[1])


class StallAccount:
    """The late cycles' accounting (module doc). Open it in the loop's thread."""

    def __init__(self, cpu: int | None, threshold: float = 1e-3):
        self.cpu, self.threshold = cpu, threshold
        self.late: list[dict] = []
        self.n_late = 0
        self.total = {"lateness_us": 0.0, "ran_us": 0.0, "waited_us": 0.0, "asleep_us": 0.0}
        self._pending: list[tuple[int, dict, int]] = []
        try:
            self._fd = os.open("/proc/thread-self/schedstat", os.O_RDONLY)
            self._fs = os.open("/proc/stat", os.O_RDONLY)
        except OSError:
            self._fd = self._fs = -1
        self.ok = self._fd >= 0
        self._raw = b""
        self._mark_ns = 0
        self._steal_k = 0
        self._steal_raw = b""

    def _pread(self, fd: int, n: int) -> bytes:
        try:
            return os.pread(fd, n, 0)
        except OSError:
            return b""

    def start(self) -> None:
        """At the first deadline: the run's baselines."""
        self._ru0 = resource.getrusage(resource.RUSAGE_THREAD)
        self._steal0 = _steal_ns(self._pread(self._fs, 65536)) if self.ok else {}
        self._steal_raw = b""

    def mark(self) -> None:
        """Before the wait (every cycle)."""
        if self.ok:
            self._raw = os.pread(self._fd, 128, 0)
            self._mark_ns = time.monotonic_ns()

    def cycle_late(self, k: int, t: float, lateness: float, start_ns: int) -> None:
        """Cycle ``k`` started ``lateness`` [s] late (call only above ``threshold``)."""
        self.n_late += 1
        if not (self.ok and self._raw):
            return
        now = self._pread(self._fd, 128)
        r0, d0 = _schedstat(self._raw)
        r1, d1 = _schedstat(now)
        window = (start_ns - self._mark_ns) * 1e-3
        ran, waited = (r1 - r0) * 1e-3, (d1 - d0) * 1e-3
        asleep = max(0.0, window - ran - waited)
        parts = {"ran": ran, "waited": waited, "asleep": asleep}
        rec = {"cycle": k, "t": round(t, 6), "lateness_us": round(lateness * 1e6, 1),
               "window_us": round(window, 1), "ran_us": round(ran, 1), "waited_us": round(waited, 1),
               "asleep_us": round(asleep, 1), "kind": max(parts, key=parts.__getitem__)}
        self.total["lateness_us"] += lateness * 1e6
        for key, v in parts.items():
            self.total[f"{key}_us"] += v
        if len(self.late) < KEEP:
            self.late.append(rec)
            if self._steal_raw:
                self._pending.append((k + STEAL_AFTER, rec, self._steal_cpu(self._steal_raw)))

    def _steal_cpu(self, raw: bytes) -> int:
        return _steal_ns(raw).get(self.cpu if self.cpu is not None else -1, 0)

    def tick(self, k: int) -> None:
        """In the slack of every cycle: the periodic steal sample, the pending late cycles' steal."""
        if not self.ok:
            return
        if self._pending and self._pending[0][0] <= k:
            s1 = self._steal_cpu(self._pread(self._fs, 65536))
            while self._pending and self._pending[0][0] <= k:
                _, rec, s0 = self._pending.pop(0)
                rec["steal_ms"] = (s1 - s0) / 1e6
        if k - self._steal_k >= STEAL_EVERY:
            self._steal_raw = self._pread(self._fs, 65536)
            self._steal_k = k

    def summary(self) -> dict:
        out: dict = {"threshold_us": self.threshold * 1e6, "cpu": self.cpu, "late_cycles": self.n_late,
                     "sum_us": {k: round(v, 1) for k, v in self.total.items()}}
        if hasattr(self, "_ru0"):
            ru = resource.getrusage(resource.RUSAGE_THREAD)
            out["loop_thread"] = {"voluntary_switches": ru.ru_nvcsw - self._ru0.ru_nvcsw,
                                  "involuntary_switches": ru.ru_nivcsw - self._ru0.ru_nivcsw,
                                  "major_faults": ru.ru_majflt - self._ru0.ru_majflt,
                                  "minor_faults": ru.ru_minflt - self._ru0.ru_minflt}
            if self.ok:
                s1 = _steal_ns(self._pread(self._fs, 65536))
                out["steal_ms"] = {f"cpu{c}": (v - self._steal0.get(c, v)) / 1e6 for c, v in s1.items()}
        out["late"] = self.late
        return out

    def close(self) -> None:
        for fd in (self._fd, self._fs):
            if fd >= 0:
                os.close(fd)
        self._fd = self._fs = -1
        self.ok = False
