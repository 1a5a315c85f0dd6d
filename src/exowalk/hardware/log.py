"""A per-cycle log that never blocks the loop and survives ``kill -9``.

The loop writes each cycle's numbers into the next row of a preallocated ring buffer
(``row()`` then ``commit()``: a few array stores, no allocation, no I/O, no lock). A writer
thread drains the ring: it formats complete CSV lines and hands them to the kernel with one
``os.write`` per batch on an ``O_APPEND`` file descriptor at least every ``flush`` seconds
(20 ms by default, at most 50 ms). Data handed to the kernel survive the death of the process,
so after ``kill -9`` the file holds every cycle up to at most ``flush`` + one batch's
formatting before the kill. (A power cut is different: the writer also ``fsync``s once a
second.) If the kill lands inside a write, the last line can be cut: :func:`read_log` drops
a line without its newline; pandas' ``read_csv`` and MATLAB's ``readtable`` read the rest.

To keep the writer off the loop's critical path the loop *invites* it (``invite``) right
after a cycle's work, with the time until its next deadline; the writer formats rows only
inside that window and otherwise waits (with a timeout of ``flush``, so a stuck loop is
still logged). If the ring is full the loop drops the row and counts it (``dropped``) rather
than wait.

Text columns (phase, safety state, trip reason) are stored as integer codes and written as
names; trip events also go, as JSON lines, to ``events.jsonl`` beside the CSV.
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import numpy as np

_FLOAT = "%.9g"


class CycleLog:
    def __init__(self, path: str | Path, columns: list[str], *, formats: dict[str, str] | None = None,
                 names: dict[str, list[str]] | None = None, capacity: int = 8192, flush: float = 0.02,
                 events_path: str | Path | None = None):
        if not 0 < flush <= 0.05:
            raise ValueError("flush must be in (0, 0.05] s")
        self.path = Path(path)
        self.columns = list(columns)
        self.index = {c: i for i, c in enumerate(self.columns)}
        formats = formats or {}
        self._names = {self.index[c]: v for c, v in (names or {}).items()}
        specs = []
        for i, c in enumerate(self.columns):
            specs.append("%s" if i in self._names else formats.get(c, _FLOAT))
        self._fmt = ",".join(specs) + "\n"
        self.capacity = int(capacity)
        self.buf = np.zeros((self.capacity, len(self.columns)))
        self.head = 0  # rows committed by the loop (only the loop writes it)
        self.tail = 0  # rows written by the writer (only the writer writes it)
        self.dropped = 0
        self.flush = float(flush)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        os.write(self._fd, (",".join(self.columns) + "\n").encode())
        self._events_fd = None
        if events_path is not None:
            self._events_fd = os.open(events_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        self._events: list[dict] = []
        self._events_written = 0
        self._window_end = 0.0  # monotonic time until which the writer may work
        self._wake = threading.Event()
        self._stop = False
        self._last_sync = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="exowalk-log", daemon=True)
        self._thread.start()

    # -- loop side (no allocation, no I/O) -------------------------------------------------
    def row(self) -> np.ndarray | None:
        """The next free row to fill, or None when the ring is full (the row is dropped)."""
        if self.head - self.tail >= self.capacity:
            self.dropped += 1
            return None
        return self.buf[self.head % self.capacity]

    def commit(self) -> None:
        self.head += 1

    def event(self, ev: dict) -> None:
        """Record a trip or other event (rare: allocates)."""
        self._events.append(ev)

    def invite(self, window: float) -> None:
        """Let the writer work for ``window`` seconds from now (the loop's idle time)."""
        self._window_end = time.monotonic() + window
        if self.head - self.tail > 0:
            self._wake.set()

    # -- writer ---------------------------------------------------------------------------
    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop:
            self._wake.wait(self.flush)
            self._wake.clear()
            now = time.monotonic()
            forced = now - last >= self.flush
            if forced or now < self._window_end:
                self._drain(respect_window=not forced)
                last = time.monotonic()

    def _format(self, i: int) -> str:
        vals = self.buf[i % self.capacity].tolist()
        for k, table in self._names.items():
            c = int(vals[k])
            vals[k] = table[c] if 0 <= c < len(table) else "none"
        return self._fmt % tuple(vals)

    def _drain(self, respect_window: bool = False) -> None:
        head = self.head
        lines = []
        i = self.tail
        while i < head:
            if respect_window and time.monotonic() > self._window_end:
                break
            lines.append(self._format(i))
            i += 1
        if lines:
            os.write(self._fd, "".join(lines).encode())
            self.tail = i
        if self._events_fd is not None and self._events_written < len(self._events):
            new = self._events[self._events_written:]
            os.write(self._events_fd, "".join(json.dumps(e) + "\n" for e in new).encode())
            self._events_written += len(new)
        now = time.monotonic()
        if now - self._last_sync > 1.0:
            os.fsync(self._fd)
            self._last_sync = now

    def close(self) -> None:
        """Stop the writer and write everything left (call once, off the hot path)."""
        if self._stop:
            return
        self._stop = True
        self._wake.set()
        self._thread.join()
        self._drain()
        os.fsync(self._fd)
        os.close(self._fd)
        if self._events_fd is not None:
            os.close(self._events_fd)

    def __enter__(self) -> "CycleLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_log(path: str | Path):
    """The log as a pandas DataFrame, without a last line cut by a crash."""
    import io

    import pandas as pd

    raw = Path(path).read_bytes()
    if raw and not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
    return pd.read_csv(io.BytesIO(raw))
