"""The live view of ``exowalk run --live``: the loop's log rows, as they happen, on Foxglove's
WebSocket protocol, read-only, from a process of its own.

**Two processes.** The loop's process holds :class:`LiveView` (the loop's ``telemetry``); a
publisher process, spawned by :meth:`LiveView.open` (``python -m exowalk.hardware.live``, like
the log writer of :mod:`exowalk.hardware.log`), runs the Foxglove SDK's server (``foxglove-sdk``,
the ``live`` extra), encodes the messages and sends them. The loop's process imports neither the
SDK nor the encoder and starts no thread: nothing in it can hold its GIL while the loop waits
(the module doc of :mod:`exowalk.hardware.loop`). The publisher keeps off the loop's CPU (every
thread it starts: its affinity is set before the server starts) at nice +10.

**The slot: one row, a sequence lock.** A shared-memory file (``/dev/shm``) holds a header of
int64 -- ``seq``, ``ready`` (1 listening, 2 topics advertised, -1 failed), ``port``, ``closed``,
``ncols``, ``published``, ``latch_seq``, ``latch_val`` -- an error text, and
one row of ``ncols`` float64 (the log row, columns in the loop's order, text columns as codes).
``offer(row)`` (the loop, each logged cycle) writes ``seq = s + 1`` (odd: being written), copies
the row, writes ``seq = s + 2``: three stores, no allocation, no lock, no system call, whatever
the publisher does (stopped, slow, gone). The publisher reads ``s0 = seq``; if ``s0`` is odd, or
``seq`` differs from ``s0`` after its copy, the copy may mix two rows and is taken again (at
most :data:`READ_TRIES` times; then that tick publishes nothing). A copy accepted is a row the
loop wrote whole. This relies on the stores becoming visible in the order they are made, as
on x86-64 (TSO; each copy is a call into NumPy, which neither the interpreter nor the compiler
reorders around the counter's stores); on a weakly ordered CPU (aarch64) a torn row is not
excluded by this lock: a wrong point on a plot, never a command (the view is read-only).

**Drop policy.** The slot holds the latest row only: the loop overwrites it at 1 kHz and the
publisher takes the latest at ``hardware.live.rate_hz`` (50 Hz by default, on absolute
deadlines; a late tick is not caught up), so the rows in between are dropped, never queued,
and a row already published (the loop stalled or ended) is not sent again. One column is a
pulse, not a state: ``command`` holds the command taken in that cycle, for one cycle (a 1 in 20
chance of being sampled). ``offer`` latches it (a nonzero value: ``latch_val`` then
``latch_seq`` + 1) and the publisher sends, in that column, the last command offered since its
previous row, else none: every command reaches the view, at most one per published row (two
within 20 ms: the later). Per client the SDK
queues at most ``message_backlog_size`` messages (:func:`backlog`: one second of 32 topics)
and drops the oldest when a client reads slower; nothing reaches back to the loop.

**Topics** are those of the export, by the same rule and the same encoding
(:class:`exowalk.io.ros.LogTopics`: ``/joint_states``, ``/joint_reference``, ``/joint_commands``,
``/exowalk/<column>`` for the session phase, the supervisor's safety state and trip, the timing
and any wearer / ground columns a log holds, ``/exowalk/torque_limit`` from
``hardware.safety.torque_limit``), stamped by the row's ``wall_time``; plus one ``/diagnostics``
message when the row's ``trip`` changes to a trip (the export's message of that event). Not
live: ``/joint_trajectory`` (the plan; the export has it).

**Read-only, on this machine.** The server advertises no capability (no ``clientPublish``,
``parameters``, ``services``, ``connectionGraph``, ``assets``, ``time``): a client can
subscribe and look, not publish, call or set. It binds ``hardware.live.host`` (127.0.0.1 by
default: this machine only); any other address is said in a warning (:attr:`LiveView.warning`).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from importlib.util import find_spec
from urllib.parse import quote

import numpy as np

from exowalk.errors import ExowalkError

HEADER = 8  # int64
SEQ, READY, PORT, CLOSED, NCOLS, PUBLISHED, LATCH_SEQ, LATCH_VAL = range(8)
ERR_BYTES = 512
OFFSET = 8 * HEADER + ERR_BYTES  # the row, float64
MAX_COLUMNS = 4096
READ_TRIES = 100
EXTRA_MODULES = ("foxglove", "rosbags")  # the ``live`` extra, as imported
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
APP = "https://app.foxglove.dev"


def open_slot(path: str | os.PathLike, create: bool = False):
    """(header int64[HEADER], error bytes, row float64[MAX_COLUMNS], mmap) over the slot file."""
    from exowalk.hardware.log_writer import map_file

    mm = map_file(path, OFFSET + 8 * MAX_COLUMNS, create)
    hdr = np.frombuffer(mm, dtype=np.int64, count=HEADER)
    err = np.frombuffer(mm, dtype=np.uint8, count=ERR_BYTES, offset=8 * HEADER)
    row = np.frombuffer(mm, dtype=np.float64, count=MAX_COLUMNS, offset=OFFSET)
    return hdr, err, row, mm


def write_row(hdr: np.ndarray, slot: np.ndarray, row: np.ndarray, seq: int) -> int:
    """The writer's side of the sequence lock: ``slot`` <- ``row`` under ``seq`` (even); returns the next even."""
    hdr[SEQ] = seq + 1
    np.copyto(slot, row)
    hdr[SEQ] = seq + 2
    return seq + 2


def read_row(hdr: np.ndarray, slot: np.ndarray, out: np.ndarray, tries: int = READ_TRIES) -> int:
    """The reader's side: copy the slot into ``out`` and return its (even) sequence number, or -1
    when every try met a write (``out`` then holds nothing to use). 0: nothing written yet."""
    for _ in range(tries):
        s0 = int(hdr[SEQ])
        if s0 & 1:
            continue
        np.copyto(out, slot)
        if int(hdr[SEQ]) == s0:
            return s0
    return -1


BACKLOG_TOPICS = 32  # a run log's topics and room for more (20 today)


def backlog(rate_hz: float, n_topics: int = BACKLOG_TOPICS) -> int:
    """Messages the server queues per client before it drops the oldest: one second of ``n_topics``."""
    return max(64, int(n_topics * rate_hz))


def missing_extra() -> str | None:
    """The first module of the ``live`` extra that is not installed, or None (looked up, not imported)."""
    for name in EXTRA_MODULES:
        try:
            if find_spec(name) is None:
                return name
        except (ImportError, ValueError):
            return name
    return None


def require_extra() -> None:
    """Raise the one-line error of ``--live`` without the ``live`` extra."""
    miss = missing_extra()
    if miss is not None:
        raise ExowalkError("--live", f"needs the live extra ({miss} is not installed): pip install 'exowalk[live]'")


def app_url(url: str) -> str:
    """The Foxglove web app opening the WebSocket ``url`` as its data source."""
    return f"{APP}/?ds=foxglove-websocket&ds.url={quote(url, safe='')}"


class LiveView:
    """The loop's side of the live view (see the module doc): :meth:`open` starts the publisher
    and its server, :meth:`start` (the loop's set-up) hands it the columns, :meth:`offer` (each
    logged cycle) the latest row, :meth:`close` (the loop's tear-down) stops it.

    ``cfg``: :class:`~exowalk.config.hardware.LiveConfig`; ``limits``: the torque limit per
    joint [N m] (``/exowalk/torque_limit``), or None; ``names``: the code -> name table of each
    text column (default: the loop's ``LOG_NAMES``); ``cpu``: the loop's CPU (``hardware.cpu``;
    None: the last allowed, the loop's own rule), which the publisher keeps off."""

    def __init__(self, cfg, limits=None, names: dict | None = None, cpu: int | None = None,
                 latch: str = "command"):
        self.cfg = cfg
        self.latch = latch
        self._li = -1  # the latched column's index (-1: none)
        self._lseq = 0
        self.limits = None if limits is None else [float(v) for v in limits]
        self.names = names
        self.cpu = cpu
        self.port: int | None = None
        self.proc: subprocess.Popen | None = None
        self._path: str | None = None
        self._seq = 0
        self._slot: np.ndarray | None = None
        self._closed = False

    # -- set-up (before the loop) ------------------------------------------------------------------
    def open(self, timeout: float = 30.0) -> LiveView:
        """Start the publisher and wait until its server listens (its start is not in the loop's time).

        Raises
        ------
        ExowalkError
            ``--live`` without the ``live`` extra; ``hardware.live`` when the server cannot
            listen (the address taken, not this machine's ...).
        """
        require_extra()
        cfg = self.cfg
        allowed = sorted(os.sched_getaffinity(0))
        cpu = allowed[-1] if self.cpu is None else int(self.cpu)
        shm = "/dev/shm" if os.path.isdir("/dev/shm") else None
        fd, self._path = tempfile.mkstemp(prefix="exowalk-live-", suffix=".slot", dir=shm)
        os.close(fd)
        self._hdr, self._err, self._row, self._mm = open_slot(self._path, create=True)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "exowalk.hardware.live", self._path, cfg.host, str(cfg.port), repr(cfg.rate_hz),
             str(cpu), str(os.getpid())],
            stdin=subprocess.PIPE, close_fds=True, start_new_session=True,  # Ctrl-C is the loop's
            env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", RUST_LOG="error"))
        t0 = time.monotonic()
        while self._hdr[READY] == 0:
            if self.proc.poll() is not None or time.monotonic() - t0 > timeout:
                break
            time.sleep(0.005)
        if self._hdr[READY] != 1:
            why = bytes(self._err).split(b"\0", 1)[0].decode(errors="replace") or (
                "the publisher did not start" if self.proc.poll() is None else
                f"the publisher exited with status {self.proc.returncode}")
            self.close()
            raise ExowalkError("hardware.live", f"cannot serve the live view on {cfg.host}:{cfg.port}: {why}")
        self.port = int(self._hdr[PORT])
        return self

    @property
    def url(self) -> str:
        """The WebSocket URL a client on this machine (or, for a wildcard address, the network) opens."""
        host = self.cfg.host
        if host in ("0.0.0.0", "::", ""):
            host = socket.gethostname()
        if ":" in host:
            host = f"[{host}]"
        return f"ws://{host}:{self.port}"

    @property
    def app_url(self) -> str:
        return app_url(self.url)

    @property
    def warning(self) -> str | None:
        """Said when the server binds an address other than this machine's loopback."""
        if self.cfg.host in LOCAL_HOSTS:
            return None
        return (f"the live view binds {self.cfg.host}:{self.port} (hardware.live.host), not 127.0.0.1: any machine "
                "that reaches it can watch this session (read-only: it takes no command)")

    # -- the loop's calls ----------------------------------------------------------------------------
    def start(self, columns: list[str], timeout: float = 30.0) -> None:
        """The loop's set-up: the log's columns (the row's layout); returns once the publisher
        advertises the topics (or is gone, or ``timeout`` [s] passed)."""
        if self.proc is None:
            self.open()
        n = len(columns)
        if n > MAX_COLUMNS:
            raise ExowalkError("hardware.live", f"{n} log columns; the live view carries at most {MAX_COLUMNS}")
        names = self.names
        if names is None:
            from exowalk.hardware.loop import LOG_NAMES as names
        self._hdr[NCOLS] = n
        self._slot = self._row[:n]
        self._li = columns.index(self.latch) if self.latch in columns else -1
        spec = {"columns": list(columns), "names": {c: list(v) for c, v in names.items() if c in columns},
                "limits": self.limits, "latch": self.latch if self._li >= 0 else None}
        try:
            self.proc.stdin.write((json.dumps(spec) + "\n").encode())
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            return  # the publisher is gone: offers go on into the slot, nobody reads them
        t0 = time.monotonic()  # the topics advertised before the loop's first deadline (not in its time)
        while self._hdr[READY] == 1 and self.proc.poll() is None and time.monotonic() - t0 < timeout:
            time.sleep(0.005)

    def offer(self, row: np.ndarray) -> None:
        """This cycle's row into the slot: three stores (and the latch of a command), never a wait,
        never an allocation that stays."""
        hdr = self._hdr
        s = self._seq
        hdr[0] = s + 1
        np.copyto(self._slot, row)
        hdr[0] = s + 2
        self._seq = s + 2
        li = self._li
        if li >= 0 and row[li] != 0.0:
            hdr[7] = row[li]  # LATCH_VAL, then LATCH_SEQ
            self._lseq += 1
            hdr[6] = self._lseq

    @property
    def error(self) -> str:
        """Why the publisher stopped before it was closed ("" while it serves or after a clean stop)."""
        if self.proc is None or self._hdr[READY] != -1:
            return ""
        return bytes(self._err).split(b"\0", 1)[0].decode(errors="replace")

    @property
    def published(self) -> int:
        """Rows the publisher has sent so far."""
        return int(self._hdr[PUBLISHED]) if self.proc is not None else 0

    def close(self, timeout: float = 5.0) -> None:
        """Stop the publisher (and its server) and remove the slot; called again: nothing."""
        if self._closed:
            return
        self._closed = True
        if self.proc is not None:
            self._hdr[CLOSED] = 1
            try:
                self.proc.stdin.close()
            except OSError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._path is not None:
            try:
                os.unlink(self._path)
            except OSError:
                pass

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close(timeout=1.0)
        except Exception:
            pass


# -- the publisher process ------------------------------------------------------------------------
def _off_cpu(cpu: int) -> None:
    try:
        others = set(os.sched_getaffinity(0)) - {cpu}
        if others:
            os.sched_setaffinity(0, others)
    except (OSError, AttributeError):
        pass
    try:
        os.nice(10)
    except OSError:
        pass


class _Publisher:
    """The publisher's topics, channels and messages of one spec (the columns, names, limits)."""

    def __init__(self, spec: dict, context, hdr, row):
        from foxglove import Channel, Schema

        from exowalk.io.ros import DIAGNOSTICS, LogTopics, msgdef, typestore

        cols = spec["columns"]
        self.ts = ts = typestore()
        self.T = ts.types
        self.topics = LogTopics(cols, spec.get("names") or {}, stamp="wall_time", limits=spec.get("limits"))
        self.hdr, self.slot = hdr, row[: len(cols)]
        self.buf = np.zeros(len(cols))
        index = {c: i for i, c in enumerate(cols)}
        self.wall = index.get("wall_time")
        self.names = spec.get("names") or {}
        self.trip_cols = {c: index.get(c) for c in ("trip", "trip_joint", "trip_value", "trip_limit", "safety",
                                                    "cycle", "t")}
        types = {**self.topics.topics, **({"/diagnostics": DIAGNOSTICS} if index.get("trip") is not None else {})}
        self.channels = {
            topic: Channel(topic, schema=Schema(name=typ, encoding="ros2msg", data=msgdef(ts, typ)),
                           message_encoding="cdr", context=context)
            for topic, typ in types.items()}
        self.last = 0
        self.last_trip = 0
        self.latch = index.get(spec.get("latch")) if spec.get("latch") else None
        self.last_latch = 0

    def tick(self) -> bool:
        """Publish the latest row if it is new; True when it did."""
        s = read_row(self.hdr, self.slot, self.buf)
        if s <= 0 or s == self.last:
            return False
        self.last = s
        buf, ts, ch = self.buf, self.ts, self.channels
        if self.latch is not None:  # the last command offered since the previous row, else none
            ls = int(self.hdr[LATCH_SEQ])
            buf[self.latch] = self.hdr[LATCH_VAL] if ls != self.last_latch else 0.0
            self.last_latch = ls
        ns = round(buf[self.wall] * 1e9) if self.wall is not None and np.isfinite(buf[self.wall]) else time.time_ns()
        for stream, msg in self.topics.messages(self.T, buf, ns):
            ch[stream.topic].log(bytes(ts.serialize_cdr(msg, stream.msgtype)), log_time=ns)
        it = self.trip_cols["trip"]
        if it is not None:
            code = int(buf[it]) if np.isfinite(buf[it]) else 0
            if code != self.last_trip and code > 0:
                self._trip(ns, code)
            self.last_trip = code
        self.hdr[PUBLISHED] += 1
        return True

    def _trip(self, ns: int, code: int) -> None:
        from exowalk.io.ros import DIAGNOSTICS, diagnostic

        def name(c: str, default: str = "") -> str:
            i = self.trip_cols[c]
            table = self.names.get(c, [])
            k = int(self.buf[i]) if i is not None and np.isfinite(self.buf[i]) else -1
            return table[k] if 0 <= k < len(table) else default

        def num(c: str) -> float:
            i = self.trip_cols[c]
            return float(self.buf[i]) if i is not None else float("nan")

        ev = {"cycle": int(num("cycle")) if np.isfinite(num("cycle")) else -1, "t": num("t"),
              "reason": name("trip", str(code)), "joint": name("trip_joint"), "value": num("trip_value"),
              "limit": num("trip_limit"), "state": name("safety"), "wall_time": ns * 1e-9}
        data = bytes(self.ts.serialize_cdr(diagnostic(self.T, ns, ev), DIAGNOSTICS))
        self.channels["/diagnostics"].log(data, log_time=ns)


def _fail(hdr, err, text: str) -> None:
    b = text.encode()[: ERR_BYTES - 1]
    err[: len(b)] = np.frombuffer(b, dtype=np.uint8)
    err[len(b)] = 0
    hdr[READY] = -1


def serve(argv: list[str]) -> int:
    """The publisher: ``SLOT HOST PORT RATE_HZ LOOP_CPU PARENT_PID`` (see the module doc)."""
    path, host, port, rate, cpu, parent = argv
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a stop is the loop's business; it closes the view
    _off_cpu(int(cpu))  # before the server starts its threads: they inherit it
    rate, parent = float(rate), int(parent)
    hdr, err, row, mm = open_slot(path)
    try:
        import foxglove

        foxglove.set_log_level("CRITICAL")  # silent: a client's refused request is its status, not a line here
        context = foxglove.Context()
        server = foxglove.start_server(name="exowalk", host=host, port=int(port), capabilities=[], services=None,
                                       context=context, message_backlog_size=backlog(rate))
    except Exception as e:  # the address taken, not this machine's, the SDK missing ...
        _fail(hdr, err, f"{type(e).__name__}: {e}")
        return 1
    hdr[PORT] = server.port
    hdr[READY] = 1
    try:
        line = sys.stdin.readline()  # the spec; EOF: the loop's process closed the view (or died)
        if not line:
            return 0
        pub = _Publisher(json.loads(line), context, hdr, row)
        hdr[READY] = 2  # the topics are advertised
        period = 1.0 / rate
        deadline = time.monotonic()
        while not hdr[CLOSED] and os.getppid() == parent:
            deadline += period
            now = time.monotonic()
            if deadline < now:  # late: no catching up, the rows in between are dropped
                deadline = now
            time.sleep(deadline - now)
            pub.tick()
        return 0
    except Exception as e:  # the view stops, the loop goes on; LiveView.error says why
        _fail(hdr, err, f"{type(e).__name__}: {e}")
        return 1
    finally:
        server.stop()


if __name__ == "__main__":
    sys.exit(serve(sys.argv[1:]))
