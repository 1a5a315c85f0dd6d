"""The live view (exowalk.hardware.live): a real WebSocket client of Foxglove's protocol against
the publisher's server -- the channels it advertises are the export's, the joint states it
sends are the rows offered, it advertises no write capability and refuses a client's, it binds
127.0.0.1 by default; an absent publisher or a stalled client never holds ``offer`` back; the
shared slot never hands a torn row."""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("foxglove")
pytest.importorskip("rosbags")
websockets = pytest.importorskip("websockets")

from websockets.sync.client import connect  # noqa: E402

from exowalk.cli import main  # noqa: E402
from exowalk.config.hardware import LiveConfig  # noqa: E402
from exowalk.errors import ExowalkError  # noqa: E402
from exowalk.hardware import live as L  # noqa: E402
from exowalk.hardware.loop import LOG_COLUMNS, LOG_NAMES  # noqa: E402
from exowalk.joints import JOINTS, columns  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30 speaks (it refuses foxglove.websocket.v1)
WRITE_CAPABILITIES = {"clientPublish", "parameters", "parametersSubscribe", "services", "connectionGraph", "assets"}
IDX = {c: i for i, c in enumerate(LOG_COLUMNS)}
LIMITS = [60.0, 70.0, 60.0, 70.0, 40.0, 40.0]


class Client:
    """A minimal client of the protocol: serverInfo, advertise, subscribe, binary message data."""

    def __init__(self, url: str):
        self._cm = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10)
        self.ws = self._cm.__enter__()
        self.info = json.loads(self.ws.recv(timeout=10))
        self.channels: dict[str, dict] = {}
        self.status: list[dict] = []
        self.subs: dict[int, str] = {}

    def _text(self, m: str) -> None:
        msg = json.loads(m)
        if msg["op"] == "advertise":
            self.channels.update({c["topic"]: c for c in msg["channels"]})
        elif msg["op"] == "status":
            self.status.append(msg)

    def wait_channels(self, topics, timeout: float = 20.0) -> None:
        end = time.monotonic() + timeout
        while not set(topics) <= set(self.channels) and time.monotonic() < end:
            try:
                m = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            if isinstance(m, str):
                self._text(m)

    def subscribe(self, topics) -> None:
        subs = [{"id": 100 + k, "channelId": self.channels[t]["id"]} for k, t in enumerate(topics)]
        self.subs.update({s["id"]: t for s, t in zip(subs, topics)})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def poll(self, timeout: float = 0.001):
        """(topic, log time [ns], payload) of the next message data, or None."""
        try:
            m = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        if isinstance(m, str):
            self._text(m)
            return None
        assert m[0] == 0x01  # message data
        sub, ns = struct.unpack_from("<IQ", m, 1)
        return self.subs[sub], ns, m[13:]

    def close(self) -> None:
        self._cm.__exit__(None, None, None)


def decoder(channel: dict):
    """Decode with the schema the server advertised (not exowalk's own typestore)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
    name = channel["schemaName"]
    if name.startswith("exowalk_msgs/"):
        ts.register(get_types_from_msg(channel["schema"], name))
    return lambda payload: ts.deserialize_cdr(payload, name)


def a_row(k: int) -> np.ndarray:
    row = np.zeros(len(LOG_COLUMNS))
    row[IDX["cycle"]] = k
    row[IDX["wall_time"]] = 1.8e9 + k * 1e-3
    row[IDX["t"]] = k * 1e-3
    row[IDX["phase"]] = LOG_NAMES["phase"].index("gait")
    for g, off in (("q", 0.1), ("dq", 0.2), ("qd", 0.3), ("dqd", 0.4), ("tau_cmd", 5.0), ("tau", 4.0)):
        for i, c in enumerate(columns(g)):
            row[IDX[c]] = off * (i + 1) + k * 1e-4
    return row


@pytest.fixture
def view():
    v = L.LiveView(LiveConfig(port=0, rate_hz=100.0), limits=LIMITS, names=LOG_NAMES).open()
    v.start(LOG_COLUMNS)
    yield v
    v.close()


def wait_for(client, topic, pred, offer=None, timeout=20.0):
    """Messages of ``topic`` until ``pred(ns, payload)``; ``offer()`` called between polls."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if offer is not None:
            offer()
        got = client.poll()
        if got is not None and got[0] == topic and pred(got[1], got[2]):
            return got
    raise AssertionError(f"no message on {topic} matched within {timeout} s")


def test_a_client_gets_the_exports_channels_the_rows_offered_and_no_write_capability(view):
    from exowalk.io.ros import LogTopics

    c = Client(view.url)
    try:
        assert c.info["op"] == "serverInfo"
        assert not WRITE_CAPABILITIES & set(c.info["capabilities"]) and c.info["capabilities"] == []
        assert not c.info.get("supportedEncodings")
        want = LogTopics(LOG_COLUMNS, LOG_NAMES, stamp="wall_time", limits=LIMITS).topics
        c.wait_channels(list(want) + ["/diagnostics"])
        assert {t: ch["schemaName"] for t, ch in c.channels.items()} == {**want, "/diagnostics":
                                                                         "diagnostic_msgs/msg/DiagnosticArray"}
        c.subscribe(["/joint_states", "/exowalk/phase", "/exowalk/torque_limit"])
        k = [0]

        def offer():
            k[0] += 1
            view.offer(a_row(k[0]))

        js = decoder(c.channels["/joint_states"])
        ns, payload = wait_for(c, "/joint_states", lambda ns, p: True, offer)[1:]
        m = js(payload)
        kk = round((ns * 1e-9 - 1.8e9) * 1e3)  # the row it came from, by its stamp
        row = a_row(kk)
        assert ns == round(row[IDX["wall_time"]] * 1e9) == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert list(m.name) == list(JOINTS)
        assert np.array_equal(m.position, row[[IDX[x] for x in columns("q")]])
        assert np.array_equal(m.velocity, row[[IDX[x] for x in columns("dq")]])
        assert np.array_equal(m.effort, row[[IDX[x] for x in columns("tau")]])
        phase = decoder(c.channels["/exowalk/phase"])(wait_for(c, "/exowalk/phase", lambda ns, p: True, offer)[2])
        assert phase.data == "gait"
        lim = decoder(c.channels["/exowalk/torque_limit"])(
            wait_for(c, "/exowalk/torque_limit", lambda ns, p: True, offer)[2])
        assert list(lim.upper) == LIMITS and list(lim.lower) == [-v for v in LIMITS]
        # a client that tries to write, set, call or fetch is refused, and the stream goes on
        for m in ({"op": "advertise", "channels": [{"id": 1, "topic": "/cmd", "encoding": "json",
                                                     "schemaName": "cmd"}]},
                  {"op": "setParameters", "parameters": [{"name": "stretch", "value": 2.0}]},
                  {"op": "subscribeParameterUpdates", "parameterNames": ["stretch"]},
                  {"op": "subscribeConnectionGraph"},
                  {"op": "fetchAsset", "uri": "file:///etc/hostname", "requestId": 1}):
            c.ws.send(json.dumps(m))
        c.ws.send(struct.pack("<BI", 0x01, 1) + b'{"command": "start"}')  # message data on that channel
        c.ws.send(struct.pack("<BIII", 0x02, 1, 1, 4) + b"json{}")  # a service call
        refused = ("clientPublish", "parameters", "parametersSubscribe", "connection graph", "assets",
                   "Unknown channel")
        end = time.monotonic() + 10.0
        while len(c.status) < len(refused) and time.monotonic() < end:
            offer()
            c.poll()
        assert all(s["level"] == 2 for s in c.status)  # errors
        for why in refused:
            assert any(why in s["message"] for s in c.status), (why, c.status)
        before = k[0]
        got = wait_for(c, "/joint_states", lambda ns, p: ns > round((1.8e9 + before * 1e-3) * 1e9), offer)
        assert got is not None
    finally:
        c.close()


def test_it_binds_127_0_0_1_by_default_and_says_so_otherwise(view):
    assert LiveConfig().host == "127.0.0.1" and view.cfg.host == "127.0.0.1"
    port = f"{view.port:04X}"
    listening = [line.split()[1] for line in open("/proc/net/tcp").read().splitlines()[1:]
                 if line.split()[1].endswith(":" + port) and line.split()[3] == "0A"]
    assert listening == [f"0100007F:{port}"]  # 127.0.0.1, listening
    assert view.warning is None and view.url == f"ws://127.0.0.1:{view.port}"
    assert view.app_url == ("https://app.foxglove.dev/?ds=foxglove-websocket&ds.url=ws%3A%2F%2F127.0.0.1%3A"
                            f"{view.port}")
    other = L.LiveView(LiveConfig(host="0.0.0.0"))
    other.port = 8765
    assert "0.0.0.0:8765" in other.warning and "hardware.live.host" in other.warning


def test_offer_never_waits_for_a_stopped_publisher_and_the_latest_row_wins(view):
    c = Client(view.url)
    try:
        c.wait_channels(["/joint_states"])
        c.subscribe(["/joint_states"])
        os.kill(view.proc.pid, signal.SIGSTOP)  # absent: the publisher does not read at all
        try:
            rows = [a_row(k) for k in range(1, 20001)]
            view.offer(rows[0])
            tracemalloc.start()
            for r in rows:
                view.offer(r)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
        finally:
            os.kill(view.proc.pid, signal.SIGCONT)
        assert peak < 2048, peak  # no allocation that stays, no queue
        last = round(rows[-1][IDX["wall_time"]] * 1e9)
        seen = []
        wait_for(c, "/joint_states", lambda ns, p: seen.append(ns) or ns == last)
        assert len(seen) < 100  # the 20000 rows in between were dropped, not queued
    finally:
        c.close()


def test_every_command_taken_reaches_the_view_though_it_lasts_one_cycle(view):
    """The log's command column is a one-cycle pulse; the 50 Hz sample would miss most. Each
    command offered is sent once, in the next row published; the rows after it say none."""
    c = Client(view.url)
    try:
        c.wait_channels(["/exowalk/command"])
        c.subscribe(["/exowalk/command"])
        dec = decoder(c.channels["/exowalk/command"])
        names = LOG_NAMES["command"]
        taken = ["faster", "longer", "stop"]
        got = []
        k = 0
        for name in taken:
            row = a_row(k := k + 1)
            row[IDX["command"]] = names.index(name)
            view.offer(row)  # one cycle with the command, then cycles without
            t_end = time.monotonic() + 10.0
            while time.monotonic() < t_end:
                view.offer(a_row(k := k + 1))
                time.sleep(0.001)
                m = c.poll()
                if m is not None:
                    got.append(dec(m[2]).data)
                    if got[-1] == name:
                        break
            # a few rows of none before the next command
            n_none = len(got)
            while len(got) < n_none + 2:
                view.offer(a_row(k := k + 1))
                time.sleep(0.001)
                m = c.poll()
                if m is not None:
                    got.append(dec(m[2]).data)
        assert [g for g in got if g != "none"] == taken
    finally:
        c.close()


def test_a_client_that_never_reads_does_not_stall_the_others(view):
    """A raw client subscribes to every channel and never reads (its TCP buffers fill); offers
    go on and a second client still gets the newest row."""
    slow = socket.create_connection(("127.0.0.1", view.port))
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    slow.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{view.port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
                  f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n").encode())
    c = Client(view.url)
    try:
        c.wait_channels(["/joint_states"])
        ids = [ch["id"] for ch in c.channels.values()]
        sub = json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": i} for i in ids]}).encode()
        mask = b"\x00\x00\x00\x00"  # a client frame is masked; a zero mask leaves the payload as it is
        slow.sendall(bytes([0x81, 0xFE]) + struct.pack(">H", len(sub)) + mask + sub)
        k = 0
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:  # 2 s of rows at 1 kHz into a server with a client that never reads
            k += 1
            view.offer(a_row(k))
            time.sleep(0.001)
        c.subscribe(["/joint_states"])
        last = round(a_row(k)[IDX["wall_time"]] * 1e9)
        assert wait_for(c, "/joint_states", lambda ns, p: ns == last)
    finally:
        c.close()
        slow.close()


def test_an_address_taken_is_one_error_naming_the_field():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    try:
        with pytest.raises(ExowalkError) as e:
            L.LiveView(LiveConfig(port=s.getsockname()[1])).open()
        assert e.value.field == "hardware.live" and str(s.getsockname()[1]) in str(e.value)
    finally:
        s.close()


def test_without_the_extra_live_is_one_line_naming_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(L, "EXTRA_MODULES", ("foxglove_is_not_installed_here",))
    with pytest.raises(SystemExit) as e:
        main(["run", "--backend", "sim", "--clock", "virtual", "--duration", "1", "--live", "--out",
              str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "exowalk[live]" in err and "--live" in err
    assert not (tmp_path / "r").exists()


# -------------------------------------------------------------------------- the sequence lock
class _Seq:
    """A header whose seq reads from a script (what a writer did between two reads)."""

    def __init__(self, values):
        self.values = list(values)

    def __getitem__(self, i):
        return self.values.pop(0) if len(self.values) > 1 else self.values[0]


def test_the_reader_takes_no_copy_met_by_a_write():
    slot, out = np.arange(4.0), np.zeros(4)
    assert L.read_row(_Seq([3]), slot, out, tries=5) == -1  # always odd: a write in progress
    assert L.read_row(_Seq([2, 4, 4, 6, 6, 8, 8, 10, 10, 12]), slot, out, tries=5) == -1  # changed under each copy
    assert L.read_row(_Seq([2, 4, 4, 4]), slot, out, tries=5) == 4 and np.array_equal(out, slot)  # second try
    assert L.read_row(_Seq([0]), slot, out) == 0  # nothing written yet


WRITER = """
import sys, numpy as np
from exowalk.hardware.live import open_slot, write_row, CLOSED
hdr, err, row, mm = open_slot(sys.argv[1])
a, b = np.load(sys.argv[2]), np.load(sys.argv[3])
slot, seq = row[:len(a)], 0
hdr[4] = 1
while not hdr[CLOSED]:
    seq = write_row(hdr, slot, a, seq)
    seq = write_row(hdr, slot, b, seq)
"""


@settings(max_examples=5, deadline=None)
@given(n=st.integers(1, 2048), seed=st.integers(0, 2**32 - 1))
def test_the_slot_never_hands_a_torn_row(tmp_path_factory, n, seed):
    """A writer process alternates two rows as fast as it can; every row the reader accepts is
    one of them whole."""
    d = tmp_path_factory.mktemp("slot")
    rng = np.random.default_rng(seed)
    a = rng.standard_normal(n)
    b = a + 1.0 + rng.random(n)  # differs from a in every element
    np.save(d / "a.npy", a)
    np.save(d / "b.npy", b)
    path = d / "slot"
    hdr, _, row, mm = L.open_slot(path, create=True)
    w = subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(d / "a.npy"), str(d / "b.npy")],
                         env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    try:
        while not hdr[4] and w.poll() is None:
            time.sleep(0.001)
        out = np.empty(n)
        got = {"a": 0, "b": 0, "none": 0}
        t_end = time.monotonic() + 0.25
        while time.monotonic() < t_end:
            s = L.read_row(hdr, row[:n], out)
            if s <= 0:
                got["none"] += 1
                continue
            if np.array_equal(out, a):
                got["a"] += 1
            else:
                assert np.array_equal(out, b), "a torn row"
                got["b"] += 1
        assert got["a"] + got["b"] > 0
    finally:
        hdr[L.CLOSED] = 1
        w.wait(10)


# -------------------------------------------------------------------------- end to end
@pytest.mark.slow
def test_run_live_serves_the_rows_of_its_log(tmp_path):
    """``exowalk run --live``: the URL printed, a client connected during the session, every
    joint state it got equal to the row of log.csv with that wall_time."""
    import pandas as pd

    cfg = tmp_path / "live.toml"
    cfg.write_text("[hardware]\nstart_ramp = 0.5\nhold_time = 0.0\n[hardware.live]\nport = 0\n")
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "exowalk", "run", "--backend", "sim", "--duration", "3", "--live",
                          "--no-estop-key", "--config", str(cfg), "--out", str(out)],
                         stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    lines = []
    try:
        for line in p.stderr:
            lines.append(line)
            if "live view at ws://" in line:
                break
        url = line.split("live view at ", 1)[1].split()[0]
        assert "app.foxglove.dev" in line and "127.0.0.1" in url
        c = Client(url)
        c.wait_channels(["/joint_states"])
        c.subscribe(["/joint_states"])
        js = decoder(c.channels["/joint_states"])
        got = []
        while p.poll() is None:
            try:
                m = c.poll(timeout=0.05)
            except websockets.exceptions.ConnectionClosed:  # the session ended: the server stopped
                break
            if m is not None:
                got.append((m[1], js(m[2])))
        c.close()
        p.wait(60)
        lines += p.stderr.readlines()
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, "".join(lines)
    log = pd.read_csv(out / "log.csv")
    wall = log.wall_time.to_numpy()
    assert len(got) > 20
    q = log[columns("q")].to_numpy()
    for ns, m in got:
        i = int(np.argmin(np.abs(wall - ns * 1e-9)))
        assert abs(wall[i] - ns * 1e-9) < 2e-6  # the stamp is that row's wall_time (the log keeps 6 decimals)
        assert np.allclose(m.position, q[i], rtol=1e-8, atol=1e-12)  # the log's 9 significant digits
