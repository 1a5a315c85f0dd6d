"""CiA-402 drives over EtherCAT (CANopen over EtherCAT, CoE) with pysoem -- the paper's bus.

pysoem is an optional extra (``pip install 'exowalk[ethercat]'``), imported only when this
backend is opened; without it, or without a network interface that reaches the drives,
``open`` raises an :class:`~exowalk.errors.ExowalkError` that says so.

Set-up: ``config_init`` finds the slaves; for each drive (``hardware.ethercat.slaves`` gives
its position), in PRE-OP, CoE SDOs assign and map the process data exactly as the CANopen
transport maps its PDOs (same CiA-402 objects, written once in :mod:`exowalk.hardware.cia402`):

- RxPDO 0x1600 -> 0x1C12: controlword 0x6040, target torque 0x6071, modes of operation 0x6060
  (+ 8 bit pad), 6 bytes;
- TxPDO 0x1A00 -> 0x1C13: statusword 0x6041, position 0x6064, velocity 0x606C, torque 0x6077,
  digital inputs 0x60FD, error code 0x603F, 18 bytes;
- 0x6060 = 10 (cyclic synchronous torque);

Multi-axis drives (``hardware.ethercat.axes_per_slave``; the paper's four Copley two-axis
drives serve eight joints): axis ``n`` of a slave has its CiA-402 objects at ``+n * 0x800``
(axis B's controlword is 0x6840, its position 0x6864) and its PDO mappings at
``0x1600/0x1A00 + n * 0x10`` (the ETG.6010 convention; check a drive's ESI file); the slave's
assignment 0x1C12/0x1C13 lists its axes in ascending order, and so does its process data.
``hardware.ethercat.axes`` gives each joint's axis; ``hold_axes`` the ``[slave, axis]`` pairs
the host only holds: RxPDO controlword, target position 0x607A, mode (8 bytes), mode 8
(cyclic synchronous position) at position 0, the drive's own position loop doing the holding
(the paper's two hip yaw joints, while the six planned joints are tracked). A held axis walks
the state machine with the others; its fault, disable or loss shows as a fault of the first
joint on the same drive.

then ``config_map``, distributed clocks (SYNC0 at the loop period) when the drive supports
them, SAFE-OP, one process-data exchange, OP. Each cycle ``write`` fills the outputs and
exchanges the frame (``send_processdata`` + ``receive_processdata``); ``read`` decodes the
inputs of that exchange. The working counter tells whether every slave answered: a short
one marks all samples stale and, if it persists, the supervisor trips STALE_FEEDBACK; a slave
that leaves OP is reported not alive (DRIVE_LOST).

What only real hardware can test (none of this is exercised by the test suite, which runs
this transport against an in-memory stand-in of pysoem): the NIC and raw-socket permissions;
slave discovery and the drives' own object dictionaries (a Copley drive may need its
vendor objects or different PDO sizes); the SDO mapping being accepted in PRE-OP; the EtherCAT
state machine INIT -> PRE-OP -> SAFE-OP -> OP and AL status codes; distributed-clock
synchronisation and SYNC0 jitter; the sync-manager watchdog that stops a drive when the host
stops sending (set it, typically 100 ms, in the drive); working-counter errors on a real cable;
the frame round-trip time within the 1 ms period; the drive's fault reaction and quick-stop
ramps on a real motor; and the encoder homing that sets ``hardware.drive.zero_counts``.
"""

from __future__ import annotations

import struct

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.errors import ExowalkError
from exowalk.hardware import cia402 as c4
from exowalk.hardware.bus import JointState
from exowalk.hardware.cia402_host import CiA402Host
from exowalk.joints import N_JOINTS

RX_MAP = [(c4.CONTROLWORD, 0, 16), (c4.TARGET_TORQUE, 0, 16), (c4.MODES_OF_OPERATION, 0, 8), (0, 0, 8)]
RX_HOLD_MAP = [(c4.CONTROLWORD, 0, 16), (c4.TARGET_POSITION, 0, 32), (c4.MODES_OF_OPERATION, 0, 8), (0, 0, 8)]
TX_MAP = [(c4.STATUSWORD, 0, 16), (c4.POSITION_ACTUAL, 0, 32), (c4.VELOCITY_ACTUAL, 0, 32),
          (c4.TORQUE_ACTUAL, 0, 16), (c4.DIGITAL_INPUTS, 0, 32), (c4.ERROR_CODE, 0, 16)]
RX = struct.Struct("<Hhbx")
RX_HOLD = struct.Struct("<Hibx")
TX = struct.Struct("<HiihIH")


def axis_map(entries, axis: int):
    """A PDO mapping for axis ``axis`` of a drive: each CiA-402 object at +axis * 0x800."""
    return [(c4.axis_object(idx, axis) if idx else 0, sub, bits) for idx, sub, bits in entries]


class Layout:
    """Which slave and axis serve which joint, from ``hardware.ethercat``.

    ``axes`` lists the host's axes in process-image order: the six joints, then the held axes,
    each as ``(slave position, axis)``. Per slave (in ``slaves`` order) ``slots`` gives its
    axes in ascending axis number, as ``(host axis, axis, held)``: the order of its PDO
    assignment (0x1C12/0x1C13) and so of its process data."""

    def __init__(self, ec):
        self.axes = list(zip(ec.slaves, ec.axes)) + [(h[0], h[1]) for h in ec.hold_axes]
        self.n_hold = len(ec.hold_axes)
        self.slaves = sorted({p for p, _ in self.axes})
        self.slots = {p: sorted(((i, a, i >= N_JOINTS) for i, (q, a) in enumerate(self.axes) if q == p),
                                key=lambda slot: slot[1]) for p in self.slaves}
        # a held axis's faults show on a joint of its drive (the first), else on joint 0
        self.owner = [next((j for j in range(N_JOINTS) if self.axes[j][0] == p), 0) for p, _ in self.axes]

    def names(self) -> tuple[str, ...]:
        return tuple(f"hold(slave {p}, axis {'ABCD'[a]})" for p, a in self.axes[N_JOINTS:])


def _import_pysoem():
    try:
        import pysoem
    except ImportError:
        raise ExowalkError(
            "--backend ethercat", "needs pysoem: pip install 'exowalk[ethercat]' (and a NIC wired to the drives)"
        ) from None
    return pysoem


class EthercatBus(CiA402Host):
    field = "hardware.ethercat"
    name = "ethercat"

    def __init__(self, hw: HardwareConfig):
        self.layout = Layout(hw.ethercat)
        super().__init__(hw, extra_axes=self.layout.names())
        self.hw = hw
        self.ec = hw.ethercat
        if len(set(zip(self.ec.slaves, self.ec.axes))) != N_JOINTS:
            raise ExowalkError("hardware.ethercat.slaves", f"needs {N_JOINTS} distinct [slave, axis] pairs")
        self.master = None
        self.drives = []  # the slaves, in layout.slaves order
        n = len(self.axis_names)
        self._err = np.zeros(n, dtype=np.int64)
        self._wkc_ok = False
        self._fresh = False
        self._op = np.zeros(n, dtype=bool)
        self._hold_target = np.zeros(self.layout.n_hold, dtype=np.int64)  # [counts]: zero position
        self.held_q = np.zeros(self.layout.n_hold)  # the held axes' positions [rad]
        j = slice(0, N_JOINTS)
        self._pos_j, self._vel_j, self._trq_j = self._pos[j], self._vel[j], self._trq[j]
        self._sw_j, self._err_j, self._op_j = self._sw[j], self._err[j], self._op[j]
        self._fault_all = np.zeros(n, dtype=bool)
        self._enabled_all = np.zeros(n, dtype=bool)

    # -- set-up -------------------------------------------------------------------------------
    def _map(self, slave) -> None:
        """PDO mapping and assignment of one slave, each of its axes at its own objects."""
        def w(index, sub, fmt, value):
            slave.sdo_write(index, sub, struct.pack("<" + fmt, value))

        slots = self.layout.slots[self._position[id(slave)]]
        w(0x1C12, 0, "B", 0)
        w(0x1C13, 0, "B", 0)
        for n, (_, axis, held) in enumerate(slots, start=1):
            rx, tx = 0x1600 + c4.PDO_AXIS_OFFSET * axis, 0x1A00 + c4.PDO_AXIS_OFFSET * axis
            for pdo, entries in ((rx, RX_HOLD_MAP if held else RX_MAP), (tx, TX_MAP)):
                w(pdo, 0, "B", 0)
                for s, (idx, sub, bits) in enumerate(axis_map(entries, axis), start=1):
                    w(pdo, s, "I", (idx << 16) | (sub << 8) | bits)
                w(pdo, 0, "B", len(entries))
            w(0x1C12, n, "H", rx)
            w(0x1C13, n, "H", tx)
            w(c4.axis_object(c4.MODES_OF_OPERATION, axis), 0, "b", c4.MODE_CSP if held else c4.MODE_CST)
            w(c4.axis_object(c4.TARGET_TORQUE, axis), 0, "h", 0)
        w(0x1C12, 0, "B", len(slots))
        w(0x1C13, 0, "B", len(slots))

    def open(self) -> None:
        pysoem = _import_pysoem()
        self.pysoem = pysoem
        m = pysoem.Master()
        try:
            m.open(self.ec.ifname)
        except Exception as err:
            raise ExowalkError(
                "hardware.ethercat.ifname",
                f"cannot open {self.ec.ifname!r}: {err} (needs root or CAP_NET_RAW; adapters: "
                f"{', '.join(a.name for a in pysoem.find_adapters())})",
            ) from None
        self.master = m
        try:
            found = m.config_init()
            if found <= 0:
                raise ExowalkError("hardware.ethercat.ifname",
                                   f"no EtherCAT slave answers on {self.ec.ifname!r} "
                                   "(is the segment wired and powered?)")
            if found <= max(self.layout.slaves):
                raise ExowalkError("hardware.ethercat.slaves",
                                   f"found {found} EtherCAT slave(s) on {self.ec.ifname}, "
                                   f"need position {max(self.layout.slaves)}")
            self.drives = [m.slaves[p] for p in self.layout.slaves]
            self._position = {id(s): p for s, p in zip(self.drives, self.layout.slaves)}
            self._slots = [self.layout.slots[p] for p in self.layout.slaves]
            for s in self.drives:
                s.setup_func = self._map  # called with the slave, PRE-OP -> SAFE-OP
            m.config_map()
            for s in self.drives:
                try:
                    s.set_watchdog("processdata", 100)  # the drive stops if the host is silent 100 ms
                except Exception:
                    pass
            try:
                m.config_dc()
                for s in self.drives:
                    s.dc_sync(True, int(round(self.period * 1e9)))
            except Exception:
                pass  # free-run: the drives then latch on frame arrival
            if m.state_check(pysoem.SAFEOP_STATE, 50_000) != pysoem.SAFEOP_STATE:
                raise ExowalkError("hardware.ethercat", f"slaves did not reach SAFE-OP: {self._al_status()}")
            for j in range(N_JOINTS):
                p, axis = self.layout.axes[j]
                s = self.drives[self.layout.slaves.index(p)]
                raw = s.sdo_read(c4.axis_object(c4.RATED_TORQUE, axis), 0)
                rated = struct.unpack("<I", raw[:4].ljust(4, b"\0"))[0] * 1e-3
                if abs(rated - self.hw.drive.rated_torque) > 1e-3 * max(rated, 1e-9) + 5e-4:
                    raise ExowalkError("hardware.drive.rated_torque",
                                       f"{self.hw.drive.rated_torque:g} N m but slave {p} axis {'ABCD'[axis]} "
                                       f"reports {rated:g} N m")
            self._exchange()
            m.state = pysoem.OP_STATE
            m.write_state()
            if m.state_check(pysoem.OP_STATE, 50_000) != pysoem.OP_STATE:
                raise ExowalkError("hardware.ethercat", f"slaves did not reach OP: {self._al_status()}")
            self._exchange()
        except BaseException:
            self.close()
            raise

    def _al_status(self) -> str:
        self.master.read_state()
        return ", ".join(f"slave {p}: state 0x{s.state:02X} ({self.pysoem.al_status_code_to_string(s.al_status)})"
                         for p, s in zip(self.layout.slaves, self.drives))

    # -- the cycle ----------------------------------------------------------------------------
    def _exchange(self) -> None:
        for s, slots in zip(self.drives, self._slots):
            out = bytearray()
            for i, _, held in slots:
                if held:
                    out += RX_HOLD.pack(int(self._cw[i]), int(self._hold_target[i - N_JOINTS]), c4.MODE_CSP)
                else:
                    out += RX.pack(int(self._cw[i]), int(self._permille[i]), c4.MODE_CST)
            s.output = bytes(out)
        m = self.master
        m.send_processdata()
        wkc = m.receive_processdata(2000)
        self._wkc_ok = wkc == m.expected_wkc
        if self._wkc_ok:
            for s, slots in zip(self.drives, self._slots):
                data = s.input
                for n, (i, _, _) in enumerate(slots):
                    (self._sw[i], self._pos[i], self._vel[i], self._trq[i], self._di[i],
                     self._err[i]) = TX.unpack_from(data, n * TX.size)
            self._op[:] = True
        self._fresh = self._wkc_ok

    def enable(self, timeout: float = 2.0) -> None:
        self.drive_to(c4.State.OPERATION_ENABLED, timeout)
        self._state_cw = c4.CW_ENABLE_OPERATION
        self._cw[:] = c4.CW_ENABLE_OPERATION

    def read(self, out: JointState) -> JointState:
        self.scaling.position(self._pos_j, out=out.q)
        self.scaling.velocity(self._vel_j, out=out.dq)
        self.scaling.torque(self._trq_j, out=out.tau)
        out.fresh[:] = self._fresh
        out.periods[:] = 1  # one exchange a cycle: a fresh sample is this cycle's
        self._fresh = False
        out.alive[:] = self._op_j
        c4.statusword_flags(self._sw, self._fault_all, self._enabled_all)
        out.fault[:] = self._fault_all[:N_JOINTS]
        out.enabled[:] = self._enabled_all[:N_JOINTS]
        out.error_code[:] = np.where(out.fault, self._err_j, 0)
        for h in range(self.layout.n_hold):  # a held axis's trouble shows on a joint of its drive
            i = N_JOINTS + h
            j = self.layout.owner[i]
            self.held_q[h] = (self._pos[i] - self._hold_target[h]) * abs(self.scaling.rad_per_count[j])
            if self._fault_all[i] or not self._enabled_all[i] or not self._op[i]:
                out.fault[j] |= bool(self._fault_all[i])
                out.enabled[j] &= bool(self._enabled_all[i])
                out.alive[j] &= bool(self._op[i])
                if self._fault_all[i]:
                    out.error_code[j] = self._err[i]
        out.estop = bool(((self._di & c4.DI_ESTOP) != 0).any())
        self._read_inputs(out)
        return out

    def write(self, tau: np.ndarray) -> None:
        super().write(tau)
        if not self._wkc_ok:
            self.master.read_state()
            for s, slots in zip(self.drives, self._slots):
                for i, _, _ in slots:
                    self._op[i] = s.state == self.pysoem.OP_STATE

    @property
    def _pause(self) -> float:
        return self.period

    def _connected(self) -> bool:
        return self.master is not None and bool(self.drives)

    def close(self) -> None:
        if self.master is None:
            return
        try:
            self.disable()
            self.master.state = self.pysoem.INIT_STATE
            self.master.write_state()
        except Exception:
            pass
        try:
            self.master.close()
        finally:
            self.master = None
