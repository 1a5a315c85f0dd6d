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
from exowalk.hardware.ethercat_transport import EthercatBus
from exowalk.hardware.sim_drive import _OD_TEMPLATE as OD
from exowalk.hardware.sim_drive import FAULT, OE, QSA, SOD, SimDrive
from exowalk.joints import INDEX


class FakeSlave:
    """A drive with ``n_axes`` axes, each a simulated drive (axis n's objects at +n * 0x800). It
    decodes the process data by the PDO assignment and mapping the host wrote, object by
    object, so a wrong mapping reaches the wrong axis or object."""

    def __init__(self, pos, n_axes=1):
        self.axes = [SimDrive(10 * pos + a + 1, lambda cob, data: None, q0=0.1 * pos + 0.01 * a)
                     for a in range(n_axes)]
        for d in self.axes:
            d.od[(0x1006, 0)] = 1000
            d.nmt = 0x05  # EtherCAT has no NMT; the drive is as good as operational
        self.drive = self.axes[0]
        self.sdo = {}
        self.name = f"fake{pos}"
        self.state = 0x01
        self.al_status = 0
        self.output = b""
        self.setup_func = None
        self.answer = True

    def _obj(self, index):
        """(the axis's drive, the object's index on axis A) of a CiA-402 object."""
        if 0x6000 <= index < 0x6000 + 0x800 * len(self.axes):
            a = (index - 0x6000) // 0x800
            return self.axes[a], index - 0x800 * a
        return self.axes[0], index

    def sdo_write(self, index, sub, data):
        self.sdo[(index, sub)] = data
        d, base = self._obj(index)
        if (base, sub) in d.od and index >= 0x6000:
            fmt = {1: "b", 2: "h", 4: "i"}[len(data)]
            d.od[(base, sub)] = struct.unpack("<" + fmt, data)[0]

    def sdo_read(self, index, sub):
        d, base = self._obj(index)
        return struct.pack("<I", d.od[(base, sub)])

    def dc_sync(self, act, t):
        self.dc = t

    def set_watchdog(self, kind, ms):
        self.watchdog = ms

    def _u(self, index, sub, fmt):
        return struct.unpack("<" + fmt, self.sdo[(index, sub)])[0]

    def entries(self, assign):
        """Per assigned PDO, its mapped objects: (drive, (index, sub), struct format)."""
        out = []
        for k in range(1, self._u(assign, 0, "B") + 1):
            pdo = self._u(assign, k, "H")
            for n in range(1, self._u(pdo, 0, "B") + 1):
                e = self._u(pdo, n, "I")
                idx, sub, bits = e >> 16, (e >> 8) & 0xFF, e & 0xFF
                if idx == 0:
                    out.append((None, None, f"{bits // 8}x"))
                    continue
                d, base = self._obj(idx)
                fmt = OD[(base, sub)][0]
                assert struct.calcsize(fmt) * 8 == bits, hex(e)
                out.append((d, (base, sub), fmt))
        return out

    @property
    def input(self):
        return b"".join(struct.pack("<" + fmt, d.od[key]) if d else bytes(struct.calcsize(fmt))
                        for d, key, fmt in self.entries(0x1C13))

    def apply_outputs(self):
        off, cws = 0, []
        for d, key, fmt in self.entries(0x1C12):
            size = struct.calcsize(fmt)
            if d is not None:
                v = struct.unpack_from("<" + fmt, self.output, off)[0]
                if key == (0x6040, 0):
                    cws.append((d, v))
                else:
                    d.od[key] = v
                    if key == (0x6060, 0):
                        d.od[(0x6061, 0)] = v
            off += size
        assert off == len(self.output), (off, len(self.output))
        for d, cw in cws:
            d._controlword(cw)


class FakeMaster:
    n_slaves = 6
    n_axes = 1
    plant = None  # a PlantJoints: the joints' axes carry the MuJoCo leg
    joint_axes = None  # [(slave, axis)] of the six joints, with a plant

    def __init__(self):
        self.slaves = [FakeSlave(i, self.n_axes) for i in range(self.n_slaves)]
        self.state = 0
        self.closed = False

    def open(self, ifname):
        if ifname != "fake0":
            raise ConnectionError(f"could not open interface {ifname}")

    def config_init(self):
        return len(self.slaves)

    def config_map(self):
        for s in self.slaves:
            if s.setup_func is not None:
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
        return 3 * sum(s.setup_func is not None for s in self.slaves)

    def send_processdata(self):
        live = [s for s in self.slaves if s.answer and s.setup_func is not None]
        for s in live:
            s.apply_outputs()
        carried = set()
        if self.plant is not None:
            joints = [self.slaves[p].axes[a] for p, a in self.joint_axes]
            self.plant.step(joints)
            carried = {id(d) for d in joints}
        for s in live:
            for d in s.axes:
                if id(d) not in carried:
                    d._step_motor()

    def receive_processdata(self, timeout):
        return 3 * sum(s.answer for s in self.slaves if s.setup_func is not None)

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


# -- the paper's bus: four two-axis drives, eight joints, the hip yaws held ----------------------
PAPER = dict(axes_per_slave=2, slaves=[0, 0, 1, 1, 3, 2], axes=[0, 1, 0, 1, 0, 0], hold_axes=[[2, 1], [3, 1]])


def _paper_hw():
    from exowalk.config.hardware import EthercatConfig

    hw = _hw()
    hw.ethercat = EthercatConfig(ifname="fake0", **PAPER)
    return hw


@pytest.fixture
def paper_bus(fake_pysoem, monkeypatch):
    monkeypatch.setattr(FakeMaster, "n_slaves", 4)
    monkeypatch.setattr(FakeMaster, "n_axes", 2)
    return fake_pysoem


def _u(slave, index, sub, fmt):
    return struct.unpack("<" + fmt, slave.sdo[(index, sub)])[0]


def test_the_dual_axis_mapping_puts_each_joint_at_its_object(paper_bus):
    hw = _paper_hw()
    bus = EthercatBus(hw)
    bus.open()
    m = paper_bus[0]
    # axis B of slave 0 (lkp): PDOs 0x1610/0x1A10, objects at +0x800
    s0 = m.slaves[0]
    assert [_u(s0, 0x1C12, k, "H") for k in (1, 2)] == [0x1600, 0x1610] and _u(s0, 0x1C12, 0, "B") == 2
    assert [_u(s0, 0x1C13, k, "H") for k in (1, 2)] == [0x1A00, 0x1A10]
    assert [_u(s0, 0x1610, k, "I") for k in (1, 2, 3)] == [0x68400010, 0x68710010, 0x68600008]
    assert [_u(s0, 0x1A10, k, "I") for k in (1, 2, 3)] == [0x68410010, 0x68640020, 0x686C0020]
    assert _u(s0, 0x1600, 1, "I") == 0x60400010
    # the held hip yaw (slave 2, axis B): target position, cyclic synchronous position
    s2 = m.slaves[2]
    assert [_u(s2, 0x1610, k, "I") for k in (1, 2, 3)] == [0x68400010, 0x687A0020, 0x68600008]
    assert s2.axes[1].od[(0x6060, 0)] == 8 and s2.axes[0].od[(0x6060, 0)] == 10
    bus.enable()
    assert all(d.state == OE for s in m.slaves for d in s.axes)
    # each joint's torque lands on its axis, each axis's position comes back as its joint's
    tau = np.array([5.0, -4.0, 3.0, -2.0, 1.5, -1.0])
    unit = 0.177 * 160 * 0.8 / 1000
    st = JointState()
    for _ in range(600):  # 0.6 s: the held axes settle at zero (their loop: 20 rad/s, critically damped)
        bus.write(tau)
        bus.read(st)
    for j, (p, a) in enumerate(zip(PAPER["slaves"], PAPER["axes"])):
        d = m.slaves[p].axes[a]
        assert d.od[(0x6071, 0)] == round(tau[j] / unit), j
        assert st.q[j] == pytest.approx(d.q, abs=2 * np.pi / (2000 * 160)), j
    assert st.fresh.all() and st.enabled.all() and not st.fault.any()
    held = [m.slaves[p].axes[a] for p, a in PAPER["hold_axes"]]
    assert all(abs(d.q0) > 0.1 for d in held)  # they started away from zero ...
    assert np.abs(bus.held_q).max() < 1e-3 and all(abs(d.q) < 1e-3 for d in held)  # ... and are held there
    # a fault of a held axis shows on the joint that shares its drive (slave 3: rhr)
    m.slaves[3].axes[1].inject("over_current")
    bus.write(tau)
    bus.read(st)
    j = INDEX["rhr"]
    assert st.fault[j] and st.error_code[j] == 0x2310 and st.fault.sum() == 1
    bus.close()


def test_the_ethercat_stand_in_carries_the_mujoco_leg(paper_bus, monkeypatch):
    """The same torques on the stand-in's drives and on a MuJoCo plant of its own give the same
    motion, to an encoder count."""
    from exowalk.config import ExowalkConfig
    from exowalk.hardware.sim_drive import PlantJoints
    from exowalk.sim.plant import MujocoPlant

    cfg = ExowalkConfig()
    hw = _paper_hw()
    q0 = np.array([0.2, 0.3, -0.1, 0.1, 0.05, -0.02])
    plant = MujocoPlant(cfg)
    plant.reset(q0)
    monkeypatch.setattr(FakeMaster, "plant", PlantJoints(plant, hw.drive.polarity))
    monkeypatch.setattr(FakeMaster, "joint_axes", list(zip(PAPER["slaves"], PAPER["axes"])))
    bus = EthercatBus(hw)
    bus.open()
    bus.enable()
    tick0 = plant.tick
    K = 200
    k = np.arange(K)[:, None]
    taus = np.array([4.0, -3.0, 2.0, 5.0, -1.5, 1.0]) * np.sin(2 * np.pi * k / 150 + np.arange(6))
    st = JointState()
    got = []
    for i in range(K):
        bus.write(taus[i])
        bus.read(st)
        got.append(st.q.copy())
    bus.close()
    ref = MujocoPlant(cfg)
    ref.reset(q0)
    for _ in range(tick0):
        ref.apply(np.zeros(6))
        ref.advance()
    unit = 0.177 * 160 * 0.8 / 1000
    expect = []
    for i in range(K):
        ref.apply(np.rint(taus[i] / unit) * unit)
        ref.advance()
        expect.append(ref.q.copy())
    expect = np.array(expect)
    assert np.abs(expect - q0).max() > 0.02
    np.testing.assert_allclose(np.array(got), expect, atol=1.01 * 2 * np.pi / (2000 * 160))
