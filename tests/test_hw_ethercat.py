"""The EtherCAT transport without hardware: a clear error without pysoem or a NIC, and the
whole CiA-402 path against an in-memory stand-in of pysoem whose slaves are simulated drives
(the same device-side state machine as on the virtual CAN bus)."""

import struct
import sys
import types

import numpy as np
import pytest

from exowalk.config.hardware import HardwareConfig
from exowalk.errors import ExowalkError
from exowalk.hardware import cia402 as c4
from exowalk.hardware.bus import JointState
from exowalk.hardware.ethercat_transport import RX, TX, EthercatBus
from exowalk.hardware.sim_drive import FAULT, OE, QSA, SOD, SimDrive


class FakeSlave:
    def __init__(self, pos):
        self.drive = SimDrive(pos + 1, lambda cob, data: None, q0=0.1 * pos)
        self.drive.od[(0x1006, 0)] = 1000
        self.sdo = {}
        self.name = f"fake{pos}"
        self.state = 0x01
        self.al_status = 0
        self.output = bytes(RX.size)
        self.setup_func = None
        self.answer = True

    def sdo_write(self, index, sub, data):
        self.sdo[(index, sub)] = data
        if (index, sub) in self.drive.od and index >= 0x6000:
            fmt = {1: "b", 2: "h", 4: "i"}[len(data)]
            self.drive.od[(index, sub)] = struct.unpack("<" + fmt, data)[0]

    def sdo_read(self, index, sub):
        return struct.pack("<I", self.drive.od[(index, sub)])

    def dc_sync(self, act, t):
        self.dc = t

    def set_watchdog(self, kind, ms):
        self.watchdog = ms

    @property
    def input(self):
        od = self.drive.od
        return TX.pack(od[(0x6041, 0)], od[(0x6064, 0)], od[(0x606C, 0)], od[(0x6077, 0)], od[(0x60FD, 0)],
                       od[(0x603F, 0)])

    def exchange(self):
        d = self.drive
        cw, torque, mode = RX.unpack(self.output)
        d.od[(0x6071, 0)] = torque
        d.od[(0x6060, 0)] = mode
        d._controlword(cw)
        d._step_motor()


class FakeMaster:
    n_slaves = 6

    def __init__(self):
        self.slaves = [FakeSlave(i) for i in range(self.n_slaves)]
        self.state = 0
        self.closed = False

    def open(self, ifname):
        if ifname != "fake0":
            raise ConnectionError(f"could not open interface {ifname}")

    def config_init(self):
        return len(self.slaves)

    def config_map(self):
        for s in self.slaves:
            s.setup_func(s)

    def config_dc(self):
        pass

    def state_check(self, state, timeout):
        for s in self.slaves:
            s.state = state
        return state

    def write_state(self):
        for s in self.slaves:
            s.state = self.state

    def read_state(self):
        pass

    @property
    def expected_wkc(self):
        return 3 * len(self.slaves)

    def send_processdata(self):
        for s in self.slaves:
            if s.answer:
                s.exchange()

    def receive_processdata(self, timeout):
        return 3 * sum(s.answer for s in self.slaves)

    def close(self):
        self.closed = True


@pytest.fixture
def fake_pysoem(monkeypatch):
    mod = types.ModuleType("pysoem")
    mod.INIT_STATE, mod.PREOP_STATE, mod.SAFEOP_STATE, mod.OP_STATE = 1, 2, 4, 8
    masters = []

    def make():
        m = FakeMaster()
        masters.append(m)
        return m

    mod.Master = make
    mod.find_adapters = lambda: [types.SimpleNamespace(name="fake0")]
    mod.al_status_code_to_string = lambda c: "ok"
    monkeypatch.setitem(sys.modules, "pysoem", mod)
    return masters


def _hw(ifname="fake0"):
    hw = HardwareConfig()
    hw.ethercat.ifname = ifname
    return hw


def test_without_pysoem_the_error_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pysoem", None)  # import pysoem -> ImportError
    with pytest.raises(ExowalkError) as e:
        EthercatBus(_hw()).open()
    assert "pip install" in str(e.value) and "ethercat" in str(e.value)


def test_a_missing_interface_is_one_clear_error(fake_pysoem):
    with pytest.raises(ExowalkError) as e:
        EthercatBus(_hw("eth9")).open()
    assert e.value.field == "hardware.ethercat.ifname" and "eth9" in e.value.problem


def test_too_few_slaves(fake_pysoem, monkeypatch):
    monkeypatch.setattr(FakeMaster, "n_slaves", 4)
    with pytest.raises(ExowalkError) as e:
        EthercatBus(_hw()).open()
    assert e.value.field == "hardware.ethercat.slaves"
    assert fake_pysoem[0].closed


def test_mapping_enable_cycle_and_fault(fake_pysoem):
    bus = EthercatBus(_hw())
    bus.open()
    m = fake_pysoem[0]
    s0 = m.slaves[0]
    assert struct.unpack("<H", s0.sdo[(0x1C12, 1)])[0] == 0x1600
    assert struct.unpack("<I", s0.sdo[(0x1A00, 2)])[0] == 0x60640020
    assert struct.unpack("<B", s0.sdo[(0x1A00, 0)])[0] == 6
    assert s0.drive.od[(0x6060, 0)] == 10 and s0.dc == 1_000_000 and s0.watchdog == 100
    assert m.state == 8  # OP
    bus.enable()
    assert all(s.drive.state == OE for s in m.slaves)
    st = JointState()
    tau = np.array([5.0, -5.0, 0.0, 1.0, 2.0, 3.0])
    for _ in range(20):
        bus.write(tau)
        bus.read(st)
    assert st.fresh.all() and st.alive.all() and st.enabled.all() and not st.fault.any()
    unit = 0.177 * 160 * 0.8 / 1000
    assert [s.drive.od[(0x6071, 0)] for s in m.slaves] == [round(x / unit) for x in tau]
    np.testing.assert_allclose(st.q, [s.drive.q for s in m.slaves], atol=2 * np.pi / (2000 * 160))
    # a slave that stops answering: the working counter is short, every sample stale
    m.slaves[3].answer = False
    bus.write(tau)
    bus.read(st)
    assert not st.fresh.any()
    m.slaves[3].answer = True
    # a drive fault shows with its error code; quick stop and disable reach the drives
    m.slaves[2].drive.inject("over_current")
    bus.write(tau)
    bus.read(st)
    assert st.fault[2] and st.error_code[2] == 0x2310 and not st.fault[[0, 1, 3, 4, 5]].any()
    bus.quick_stop()
    bus.write(tau)
    assert m.slaves[0].drive.state == QSA and m.slaves[2].drive.state == FAULT
    assert all(s.drive.od[(0x6071, 0)] == 0 for s in m.slaves)
    bus.close()
    assert m.slaves[0].drive.state == SOD and m.closed
    # enable resets the fault (15) and walks up again
    bus2 = EthercatBus(_hw())
    bus2.open()
    bus2.master.slaves[1].drive.inject("following_error")
    bus2._exchange()
    assert bus2.states()[1] == c4.State.FAULT
    bus2.enable()
    assert all(s.drive.state == OE for s in bus2.master.slaves)
    bus2.close()
