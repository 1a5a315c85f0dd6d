"""The log's formatting process: reads the shared ring of :class:`~exowalk.hardware.log.CycleLog`
and appends CSV lines to the log file.

Run as a script, ``python log_writer.py RING CSV CAPACITY NCOLS FLUSH SPEC PID`` (``PID``: the
loop's process). It imports only NumPy, not exowalk, so it starts in a fraction of a second.
The ring file holds a header of four int64 -- ``head`` (rows committed by the loop), ``tail``
(rows written here), ``closed`` (set by the loop's process at the end), ``ready`` (set here
once started: the loop starts after it, so this start-up is not in the loop's time) -- then
``CAPACITY x NCOLS`` float64 rows. Every ``FLUSH`` seconds the rows ``tail .. head`` are
formatted (``SPEC``: JSON with the printf line and the code -> name tables of text columns) and
handed to the kernel with one ``os.write`` per chunk; ``tail`` is then advanced, which frees
the rows for the loop. ``fsync`` once a second. When the loop's process has closed the log or
died (``kill -9``: this process is re-parented, its parent is no longer ``PID``), what is left
in the ring is written, the ring file removed, and the process exits.
"""

from __future__ import annotations

import json
import mmap
import os
import signal
import sys
import time

import numpy as np

HEADER = 4
HEAD, TAIL, CLOSED, READY = 0, 1, 2, 3
CHUNK = 2048


def map_file(path, size: int, create: bool = False) -> mmap.mmap:
    """A shared mapping of ``size`` bytes of the file at ``path`` (made, owner-only, if ``create``)."""
    fd = os.open(path, os.O_RDWR | (os.O_CREAT if create else 0), 0o600)
    try:
        if create:
            os.ftruncate(fd, size)
        return mmap.mmap(fd, size)
    finally:
        os.close(fd)


def open_ring(path: str, capacity: int, ncols: int, create: bool = False):
    """(header int64[4], rows float64[capacity, ncols], mmap) over the ring file."""
    mm = map_file(path, 8 * (HEADER + capacity * ncols), create)
    hdr = np.frombuffer(mm, dtype=np.int64, count=HEADER)
    rows = np.frombuffer(mm, dtype=np.float64, offset=8 * HEADER).reshape(capacity, ncols)
    return hdr, rows, mm


def formatter(spec: dict):
    """A function rows (m, ncols) -> the CSV text of those rows."""
    fmt = spec["fmt"]
    names = {int(k): v for k, v in spec["names"].items()}

    def fmt_rows(block: np.ndarray) -> str:
        out = []
        for vals in block.tolist():
            for k, table in names.items():
                c = int(vals[k])
                vals[k] = table[c] if 0 <= c < len(table) else "none"
            out.append(fmt % tuple(vals))
        return "".join(out)

    return fmt_rows


def write_rows(fd: int, rows: np.ndarray, capacity: int, a: int, b: int, fmt_rows) -> None:
    """Append rows ``a .. b`` (ring indices, ``b - a <= capacity``) to ``fd``."""
    while a < b:
        i = a % capacity
        n = min(b - a, capacity - i, CHUNK)
        os.write(fd, fmt_rows(rows[i:i + n]).encode())
        a += n


def main(argv: list[str]) -> int:
    ring, csv, capacity, ncols, flush, spec, parent = argv
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a stop is the loop's business; it closes the log
    capacity, ncols, flush = int(capacity), int(ncols), float(flush)
    fmt_rows = formatter(json.loads(spec))
    hdr, rows, mm = open_ring(ring, capacity, ncols)
    fd = os.open(csv, os.O_WRONLY | os.O_APPEND)
    parent = int(parent)  # the loop's process (passed: it may be gone before this line runs)
    tail = int(hdr[TAIL])
    hdr[READY] = 1
    last_sync = time.monotonic()
    while True:
        done = bool(hdr[CLOSED]) or os.getppid() != parent
        head = int(hdr[HEAD])
        if head > tail:
            b = min(head, tail + CHUNK)
            write_rows(fd, rows, capacity, tail, b, fmt_rows)
            tail = b
            hdr[TAIL] = tail
            if b < head:
                continue  # more waiting: no sleep
        elif done:
            break
        now = time.monotonic()
        if now - last_sync > 1.0:
            os.fsync(fd)
            last_sync = now
        if not done:
            time.sleep(flush)
    os.fsync(fd)
    os.close(fd)
    if os.getppid() != parent:  # the loop's process died: nobody else removes the ring
        try:
            os.unlink(ring)
        except OSError:
            pass
    del hdr, rows
    mm.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
