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
import time

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.errors import ExowalkError
from exowalk.hardware import cia402 as c4
from exowalk.hardware.cia402_host import CiA402Host
from exowalk.hardware.bus import JointState
from exowalk.joints import JOINTS, N_JOINTS

RX_MAP = [(c4.CONTROLWORD, 0, 16), (c4.TARGET_TORQUE, 0, 16), (c4.MODES_OF_OPERATION, 0, 8), (0, 0, 8)]
TX_MAP = [(c4.STATUSWORD, 0, 16), (c4.POSITION_ACTUAL, 0, 32), (c4.VELOCITY_ACTUAL, 0, 32),
          (c4.TORQUE_ACTUAL, 0, 16), (c4.DIGITAL_INPUTS, 0, 32), (c4.ERROR_CODE, 0, 16)]
RX = struct.Struct("<Hhbx")
TX = struct.Struct("<HiihIH")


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
        super().__init__(hw)
        self.hw = hw
        self.ec = hw.ethercat
        if len(self.ec.slaves) != N_JOINTS or len(set(self.ec.slaves)) != N_JOINTS:
            raise ExowalkError("hardware.ethercat.slaves", f"needs {N_JOINTS} distinct slave positions")
        self.master = None
        self.drives = []
        n = N_JOINTS
        self._err = np.zeros(n, dtype=np.int64)
        self._wkc_ok = False
        self._fresh = False
        self._op = np.zeros(n, dtype=bool)

    # -- set-up -------------------------------------------------------------------------------
    def _map(self, slave) -> None:
        def w(index, sub, fmt, value):
            slave.sdo_write(index, sub, struct.pack("<" + fmt, value))

        w(0x1C12, 0, "B", 0)
        w(0x1600, 0, "B", 0)
        for s, (idx, sub, bits) in enumerate(RX_MAP, start=1):
            w(0x1600, s, "I", (idx << 16) | (sub << 8) | bits)
        w(0x1600, 0, "B", len(RX_MAP))
        w(0x1C12, 1, "H", 0x1600)
        w(0x1C12, 0, "B", 1)
        w(0x1C13, 0, "B", 0)
        w(0x1A00, 0, "B", 0)
        for s, (idx, sub, bits) in enumerate(TX_MAP, start=1):
            w(0x1A00, s, "I", (idx << 16) | (sub << 8) | bits)
        w(0x1A00, 0, "B", len(TX_MAP))
        w(0x1C13, 1, "H", 0x1A00)
        w(0x1C13, 0, "B", 1)
        w(c4.MODES_OF_OPERATION, 0, "b", c4.MODE_CST)
        w(c4.TARGET_TORQUE, 0, "h", 0)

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
                                   f"no EtherCAT slave answers on {self.ec.ifname!r} (is the segment wired and powered?)")
            if found <= max(self.ec.slaves):
                raise ExowalkError("hardware.ethercat.slaves",
                                   f"found {found} EtherCAT slave(s) on {self.ec.ifname}, need position {max(self.ec.slaves)}")
            self.drives = [m.slaves[p] for p in self.ec.slaves]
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
            for j, s in enumerate(self.drives):
                rated = struct.unpack("<I", s.sdo_read(c4.RATED_TORQUE, 0)[:4].ljust(4, b"\0"))[0] * 1e-3
                if abs(rated - self.hw.drive.rated_torque) > 1e-3 * max(rated, 1e-9) + 5e-4:
                    raise ExowalkError("hardware.drive.rated_torque",
                                       f"{self.hw.drive.rated_torque:g} N m but slave {self.ec.slaves[j]} reports {rated:g} N m")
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
        return ", ".join(f"{JOINTS[j]}: state 0x{s.state:02X} ({self.pysoem.al_status_code_to_string(s.al_status)})"
                         for j, s in enumerate(self.drives))

    # -- the cycle ----------------------------------------------------------------------------
    def _exchange(self) -> None:
        for j, s in enumerate(self.drives):
            s.output = RX.pack(int(self._cw[j]), int(self._permille[j]), c4.MODE_CST)
        m = self.master
        m.send_processdata()
        wkc = m.receive_processdata(2000)
        self._wkc_ok = wkc == m.expected_wkc
        if self._wkc_ok:
            for j, s in enumerate(self.drives):
                (self._sw[j], self._pos[j], self._vel[j], self._trq[j], self._di[j],
                 self._err[j]) = TX.unpack_from(s.input)
            self._op[:] = True
        self._fresh = self._wkc_ok

    def enable(self, timeout: float = 2.0) -> None:
        self.drive_to(c4.State.OPERATION_ENABLED, timeout)
        self._state_cw = c4.CW_ENABLE_OPERATION
        self._cw[:] = c4.CW_ENABLE_OPERATION

    def read(self, out: JointState) -> JointState:
        self.scaling.position(self._pos, out=out.q)
        self.scaling.velocity(self._vel, out=out.dq)
        self.scaling.torque(self._trq, out=out.tau)
        out.fresh[:] = self._fresh
        self._fresh = False
        out.alive[:] = self._op
        sw = self._sw
        c4.statusword_flags(sw, out.fault, out.enabled)
        out.error_code[:] = np.where(out.fault, self._err, 0)
        out.estop = bool(((self._di & c4.DI_ESTOP) != 0).any())
        return out

    def write(self, tau: np.ndarray) -> None:
        super().write(tau)
        if not self._wkc_ok:
            self.master.read_state()
            for j, s in enumerate(self.drives):
                self._op[j] = s.state == self.pysoem.OP_STATE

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
