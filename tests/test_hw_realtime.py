"""The OS set-up of the real-time loop and the accounting of its late cycles (issue 10's stalls).

No timing is asserted: the OS calls are recorded through fakes, the accounting is fed known
scheduler counters, and the loop runs on a virtual clock or with ``hardware.realtime`` off.
"""

from __future__ import annotations

import json
import os

import pytest

import exowalk.hardware.realtime as L
from exowalk.config import ExowalkConfig
from exowalk.control.pd import PDController
from exowalk.hardware.bus import MockBus
from exowalk.hardware.loop import RealtimeLoop
from exowalk.hardware.realtime import VirtualClock, cpu_lock, cpu_unlock
from exowalk.hardware.stalls import KEEP, STEAL_AFTER, StallAccount
from synthetic import synthetic_trajectory


def test_one_real_time_loop_per_cpu(tmp_path):
    fd, holder = cpu_lock(3, dirs=(str(tmp_path),))
    assert fd is not None and holder is None
    assert (tmp_path / "exowalk-rt-cpu3.lock").read_text().strip() == str(os.getpid())
    fd2, holder2 = cpu_lock(3, dirs=(str(tmp_path),))
    assert fd2 is None and holder2 == os.getpid()  # a second taker is told who holds it
    other, _ = cpu_lock(2, dirs=(str(tmp_path),))   # another CPU is free
    assert other is not None
    cpu_unlock(fd)
    fd3, _ = cpu_lock(3, dirs=(str(tmp_path),))
    assert fd3 is not None
    cpu_unlock(fd3)
    cpu_unlock(other)


class _FakeLibc:
    def __init__(self, calls):
        self.calls = calls

    def mlockall(self, flags):
        self.calls.append("mlockall")
        return 0

    def munlockall(self):
        self.calls.append("munlockall")
        return 0

    def prctl(self, *a):
        self.calls.append("timer_slack")
        return 0


@pytest.fixture
def fake_os(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr(L, "LOCK_DIRS", (str(tmp_path),))
    monkeypatch.setattr(L, "_libc", lambda: _FakeLibc(calls))
    monkeypatch.setattr(L.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(L.os, "sched_setaffinity", lambda pid, cpus: calls.append(("affinity", pid, tuple(cpus))))
    monkeypatch.setattr(L.os, "sched_getscheduler", lambda pid: L.os.SCHED_OTHER)
    monkeypatch.setattr(L.os, "sched_getparam", lambda pid: L.os.sched_param(0))
    monkeypatch.setattr(L.os, "sched_setscheduler",
                        lambda pid, pol, par: calls.append(("sched", pid, pol, par.sched_priority)))
    return calls


def test_the_set_up_locks_pages_before_fifo_and_undoes_fifo_before_unlocking(fake_os):
    rt = L.Realtime(True, 1, 80)
    rep = rt.apply(helpers=[4242])
    assert rep["sched_fifo"] == "priority 80" and rep["cpu_affinity"].startswith("cpu 1")
    assert rep["mlockall"].startswith("current and future") and rep["timer_slack"] == "1 ns"
    names = [c if isinstance(c, str) else c[0] for c in fake_os]
    # mlockall while still SCHED_OTHER (it takes tens of ms of CPU), then pin, then FIFO
    assert names.index("mlockall") < names.index("affinity") < names.index("sched")
    assert ("affinity", 0, (1,)) in fake_os and ("affinity", 4242, (0,)) in fake_os
    assert ("sched", 0, L.os.SCHED_FIFO, 80) in fake_os
    n = len(fake_os)
    rt.undo()
    undo = [c if isinstance(c, str) else c[0] for c in fake_os[n:]]
    assert undo.index("sched") < undo.index("munlockall")  # never munlockall at FIFO priority
    assert fake_os[n] == ("sched", 0, L.os.SCHED_OTHER, 0)
    fd, _ = cpu_lock(1)  # undo released the CPU's lock
    assert fd is not None
    cpu_unlock(fd)


def test_a_second_loop_on_a_held_cpu_takes_no_fifo(fake_os):
    first = L.Realtime(True, 1, 80)
    first.apply(helpers=[])
    n = len(fake_os)
    second = L.Realtime(True, 1, 80)
    rep = second.apply(helpers=[])
    assert rep["sched_fifo"].startswith("not taken: cpu 1 runs the real-time loop of process")
    assert rep["cpu_affinity"] == rep["sched_fifo"]
    assert not [c for c in fake_os[n:] if not isinstance(c, str)]  # neither pinned nor FIFO
    assert second.loop_cpu is None
    second.undo()
    first.undo()


def test_a_virtual_clock_run_takes_no_real_time_features(tmp_path):
    cfg = ExowalkConfig()
    hw = cfg.hardware
    hw.realtime, hw.start_ramp, hw.stop_fade, hw.hold_time = True, 0.05, 0.02, 0.0
    traj = synthetic_trajectory(2.0)
    res = RealtimeLoop(hw, MockBus(q0=traj.q[0]), PDController(cfg.control.pd), traj, tmp_path, duration=0.2,
                       install_signals=False, clock=VirtualClock()).run()
    assert set(res.timing["realtime"].values()) == {"off (virtual clock)"}
    assert res.timing["stalls"] == {}


def test_a_wall_clock_run_accounts_its_thread(tmp_path):
    cfg = ExowalkConfig()
    hw = cfg.hardware
    hw.realtime, hw.start_ramp, hw.stop_fade, hw.hold_time = False, 0.05, 0.02, 0.0
    traj = synthetic_trajectory(2.0)
    RealtimeLoop(hw, MockBus(q0=traj.q[0]), PDController(cfg.control.pd), traj, tmp_path, duration=0.1,
                 install_signals=False).run()
    tm = json.loads((tmp_path / "timing.json").read_text())
    st = tm["stalls"]
    assert set(st["loop_thread"]) == {"voluntary_switches", "involuntary_switches", "major_faults", "minor_faults"}
    assert all(v >= 0 for v in st["loop_thread"].values())
    if os.path.exists("/proc/thread-self/schedstat"):  # every late cycle kept, up to KEEP
        assert len(st["late"]) == min(st["late_cycles"], KEEP)
    for rec in st["late"]:  # whatever the machine did: three non-negative parts, the largest named
        parts = {k: rec[f"{k}_us"] for k in ("ran", "waited", "asleep")}
        assert min(parts.values()) >= 0.0 and rec["kind"] == max(parts, key=parts.__getitem__)
    assert set(tm["os"]) >= {"kernel", "preempt", "rt_throttling"}


def _stat(steal0, steal1):
    return (f"cpu  1 2 3 4 5 6 7 {steal0 + steal1} 0 0\n"
            f"cpu0 1 2 3 4 5 6 7 {steal0} 0 0\ncpu1 1 2 3 4 5 6 7 {steal1} 0 0\nintr 5\n").encode()


def test_a_late_cycle_is_split_into_ran_waited_and_asleep_with_its_steal():
    acc = StallAccount(cpu=1)
    answers = iter([_stat(10, 20),                       # start(): the run's baseline
                    _stat(10, 22),                       # the periodic sample at cycle 50
                    b"1300000 6000000 7\n",              # the thread's counters after the late wait
                    _stat(10, 25),                       # STEAL_AFTER cycles later
                    _stat(11, 25)])                      # summary()
    acc._pread = lambda fd, n: next(answers)
    acc.ok = True
    acc.start()
    acc.tick(50)
    acc._raw, acc._mark_ns = b"1000000 2000000 5\n", 1_000_000       # before the wait: ran 1 ms, waited 2 ms
    acc.cycle_late(51, 0.051, 0.005, start_ns=7_000_000)             # a 6 ms wait, 5 ms late
    rec = acc.late[0]
    assert (rec["window_us"], rec["ran_us"], rec["waited_us"], rec["asleep_us"]) == (6000.0, 300.0, 4000.0, 1700.0)
    assert rec["kind"] == "waited" and "steal_ms" not in rec
    acc.tick(51 + STEAL_AFTER - 1)
    assert "steal_ms" not in rec  # booked at the next ticks: read STEAL_AFTER cycles later
    acc.tick(51 + STEAL_AFTER)
    assert rec["steal_ms"] == pytest.approx(30.0)  # cpu1: 3 ticks of 10 ms from the sample before it
    s = acc.summary()
    assert s["steal_ms"] == {"cpu0": pytest.approx(10.0), "cpu1": pytest.approx(50.0)}
    assert s["late_cycles"] == 1 and s["sum_us"]["waited_us"] == 4000.0
    acc.close()


def test_the_preemption_model_is_read_where_the_kernel_says_it(monkeypatch):
    monkeypatch.setattr(L, "_read", lambda p: "none voluntary (full) lazy\n" if "debug" in p else "")
    assert L.preempt_model() == "full (debugfs)"
    monkeypatch.setattr(L, "_read", lambda p: "root=/dev/vda preempt=voluntary\n" if p == "/proc/cmdline" else "")
    assert L.preempt_model() == "voluntary (command line)"
    monkeypatch.setattr(L, "_read", lambda p: {"/proc/sys/kernel/sched_rt_runtime_us": "-1\n",
                                               "/proc/sys/kernel/sched_rt_period_us": "1000000\n"}.get(p, ""))
    assert L.os_report()["rt_throttling"].startswith("off")


def test_quiet_times_every_collection_while_it_holds():
    import gc

    was = gc.isenabled()
    with L.Quiet() as q:
        assert not gc.isenabled()
        _ = [[i] for i in range(1000)]  # some young containers
        gc.collect(0)
        gc.collect(0)
        assert q.collections == 2 and q.longest_us > 0.0
    assert q._on_gc not in gc.callbacks and gc.isenabled() == was
