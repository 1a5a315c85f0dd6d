"""CiA-402 drives over CANopen (python-can + canopen): SDO set-up, PDO mapping, SYNC.

Set-up (``open``), per drive, by expedited SDO in NMT pre-operational:

- check the device type 0x1000 (profile 402), the motor rated torque 0x6076 against
  ``hardware.drive.rated_torque``;
- 0x1006 communication cycle period = the loop period, 0x1017 heartbeat = ``heartbeat_ms``;
- RPDO1 (0x200+id, synchronous): controlword 0x6040, target torque 0x6071, modes of operation
  0x6060 (5 bytes);
- TPDO1 (0x180+id, every SYNC): statusword 0x6041, position actual 0x6064, torque actual
  0x6077 (8 bytes); TPDO2 (0x280+id, every SYNC): velocity actual 0x606C, digital inputs 0x60FD
  (8 bytes). Each mapping is written the CiA-301 way: disable the PDO (COB-ID bit 31), clear
  the count, write the entries, set the count, enable;
- modes of operation 0x6060 = 10 (cyclic synchronous torque), target torque 0;

then NMT start. On the ``virtual`` interface simulated drives answer
(:mod:`exowalk.hardware.sim_drive`); given ``plant_cfg`` they carry the MuJoCo exoskeleton +
wearer (:class:`~exowalk.hardware.sim_drive.PlantJoints`). Each cycle ``write`` sends every
drive's RPDO1 and then one SYNC; the drives
apply the RPDOs at the SYNC and answer with their TPDOs, which the canopen notifier thread
stores; the next ``read`` takes them (one cycle of transport delay, as on the real bus).
A sample is *fresh* when its TPDO1 arrived since the previous read; a drive is *alive* while
its heartbeat is younger than ``heartbeat_timeout_ms``; EMCY frames give the error code.
With ``hardware.realtime`` the CAN receive thread (and the simulated drives' thread) ask for
SCHED_FIFO five below the loop's priority: a TPDO that waits for a starved thread is a stale
sample.

Digital inputs 0x60FD ride in TPDO2 beside the velocity (32 + 32 bits: the PDO is full, as
TPDO1 is): the e-stop input (bit 16) sets ``JointState.estop``, and every joint's word is
``JointState.inputs`` (the crutch buttons, :mod:`exowalk.hardware.inputs`); a read hands
them to the bus's input watcher (:meth:`~exowalk.hardware.cia402_host.CiA402Host.watch_inputs`).
They cost no frame of their own: :func:`bus_load` counts TPDO2 whole.

Bus load: one cycle is 6 RPDOs (5 data bytes), 1 SYNC and 12 TPDOs (8 bytes), 2305 bits with
worst-case stuffing (:func:`frame_bits`: 105, 55 and 135 bits a frame), i.e. 2.3 ms at
1 Mbit/s: **a single 1 Mbit/s CAN bus cannot carry six drives at 1 kHz** (see
:func:`bus_load`). On real CAN, use a >= 3.3 ms period (70 % load), or split the joints over
two buses; dropping TPDO2 (``bus_load(..., tpdo2=False)``: 1495 bits) would lose the
velocity and the digital inputs (the e-stop input and the buttons) with it. The paper's
EtherCAT does not have this limit.
"""

from __future__ import annotations

import logging
import struct
import threading
import time

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.errors import ExowalkError
from exowalk.hardware import cia402 as c4
from exowalk.hardware.bus import JointState
from exowalk.hardware.cia402_host import CiA402Host
from exowalk.joints import N_JOINTS

# The libraries' own warnings (an aborted SDO ...) would print beside exowalk's one-line errors.
for _name in ("canopen", "can"):
    logging.getLogger(_name).addHandler(logging.NullHandler())

RPDO1_MAP = [(c4.CONTROLWORD, 0, 16), (c4.TARGET_TORQUE, 0, 16), (c4.MODES_OF_OPERATION, 0, 8)]
TPDO1_MAP = [(c4.STATUSWORD, 0, 16), (c4.POSITION_ACTUAL, 0, 32), (c4.TORQUE_ACTUAL, 0, 16)]
TPDO2_MAP = [(c4.VELOCITY_ACTUAL, 0, 32), (c4.DIGITAL_INPUTS, 0, 32)]
_RPDO1 = struct.Struct("<Hhb")
_TPDO1 = struct.Struct("<Hih")
_TPDO2 = struct.Struct("<iI")


RT_PRIORITY_DROP = -5  # the CAN receive thread (and simulated drives) run SCHED_FIFO 5 below the loop


def frame_bits(data_bytes: int) -> int:
    """Worst-case bits of a standard CAN frame with ``data_bytes`` data bytes (with stuffing)."""
    core = 34 + 8 * data_bytes  # bits subject to stuffing
    return core + (core - 1) // 4 + 13


def bus_load(period: float, n_drives: int = N_JOINTS, bitrate: int = 1_000_000, tpdo2: bool = True) -> float:
    """Fraction of the CAN bus one cycle takes: >1 means the period cannot be met."""
    bits = n_drives * frame_bits(5) + frame_bits(0) + n_drives * frame_bits(8) * (2 if tpdo2 else 1)
    return bits / bitrate / period


class CanopenBus(CiA402Host):
    field = "hardware.canopen"
    name = "canopen"

    def __init__(self, hw: HardwareConfig, q0: np.ndarray | None = None, sim_kw: dict | None = None,
                 plant_cfg=None):
        """``plant_cfg`` (an ExowalkConfig): the simulated drives carry the MuJoCo leg of that
        config; without it each simulated drive moves its own simple joint (unit tests)."""
        import canopen  # noqa: F401  (fail early with a clear message if absent)

        super().__init__(hw)
        self.plant_cfg = plant_cfg
        self.plant = None
        self.rt: list[str] = []
        self.hw = hw
        self.cc = hw.canopen
        self.ids = list(self.cc.node_ids)
        self.q0 = np.zeros(N_JOINTS) if q0 is None else np.asarray(q0, dtype=np.float64)
        self.sim_kw = sim_kw or {}
        self.sim = None
        self.network = None
        self.nodes = []
        n = N_JOINTS
        self._seq = np.zeros(n, dtype=np.int64)  # TPDO1s received, per drive
        self._sample_lock = threading.Lock()
        self._seen = np.zeros(n, dtype=np.int64)
        self._hb = np.zeros(n)
        self._emcy = np.zeros(n, dtype=np.int64)
        self._rpdo_cob = [0x200 + i for i in self.ids]
        self.load = bus_load(self.period, len(self.ids), self.cc.bitrate)
        if self.load > 1.0:
            need = bus_load(1.0, len(self.ids), self.cc.bitrate)
            raise ExowalkError(
                "hardware.period",
                f"{self.period * 1e3:g} ms is too short for {len(self.ids)} CANopen drives at "
                f"{self.cc.bitrate / 1e6:g} Mbit/s: one cycle's frames take {need * 1e3:.2f} ms "
                f"(bus load {self.load:.0%}); use >= {need * 1e3 / 0.7:.1f} ms (70% load) "
                f"and the same control.rate_hz, or EtherCAT",
            )
        self._msg_cache = None
        self.syncs_sent = 0

    # -- set-up -------------------------------------------------------------------------------
    def _sdo_write(self, node, index: int, sub: int, fmt: str, value: int) -> None:
        try:
            node.sdo.download(index, sub, struct.pack("<" + fmt, value))
        except Exception as err:  # canopen raises SdoAbortedError / SdoCommunicationError
            raise ExowalkError(f"hardware.canopen node {node.id}",
                               f"SDO write 0x{index:04X}:{sub} failed: {err}") from None

    def _sdo_read(self, node, index: int, sub: int, fmt: str) -> int:
        try:
            raw = node.sdo.upload(index, sub)
        except Exception as err:
            raise ExowalkError(f"hardware.canopen node {node.id}",
                               f"SDO read 0x{index:04X}:{sub} failed: {err}") from None
        return struct.unpack("<" + fmt, raw[: struct.calcsize(fmt)].ljust(struct.calcsize(fmt), b"\0"))[0]

    def _map_pdo(self, node, comm: int, mapidx: int, cob: int, entries) -> None:
        self._sdo_write(node, comm, 1, "I", 0x80000000 | cob)  # disable
        self._sdo_write(node, mapidx, 0, "B", 0)
        for s, (idx, sub, bits) in enumerate(entries, start=1):
            self._sdo_write(node, mapidx, s, "I", (idx << 16) | (sub << 8) | bits)
        self._sdo_write(node, mapidx, 0, "B", len(entries))
        self._sdo_write(node, comm, 2, "B", 1)  # synchronous, every SYNC
        self._sdo_write(node, comm, 1, "I", cob)  # enable

    def open(self) -> None:
        import canopen

        if self.cc.interface == "virtual" and self.cc.simulate_drives:
            from exowalk.hardware.sim_drive import SimDriveNetwork

            d = self.hw.drive
            kw = dict(gear_ratio=d.gear_ratio, counts_per_rev=d.counts_per_rev, rated_torque=d.rated_torque,
                      efficiency=d.efficiency, velocity_unit=d.velocity_unit, q0=self.q0)
            if self.plant_cfg is not None:
                kw.update(plant=self._plant_joints(), zero_counts=list(d.zero_counts))
            if self.hw.realtime:
                kw["rt_priority"] = RT_PRIORITY_DROP + self.hw.priority
            kw.update(self.sim_kw)
            self.sim = SimDriveNetwork(self.cc.channel, self.ids, **kw).start()
        try:
            self.network = canopen.Network()
            self.network.NOTIFIER_CYCLE = 0.05  # its reader wakes this often: disconnect takes no longer
            kwargs = dict(interface=self.cc.interface, channel=self.cc.channel)
            if self.cc.interface != "virtual":
                kwargs["bitrate"] = self.cc.bitrate
            self.network.connect(**kwargs)
            if self.hw.realtime:  # the CAN receive thread: a TPDO waiting in it is a stale sample
                from exowalk.hardware.realtime import set_fifo

                self.rt = [set_fifo(t.native_id, RT_PRIORITY_DROP + self.hw.priority)
                           for t in getattr(self.network.notifier, "_readers", []) if hasattr(t, "native_id")]
        except Exception as err:
            self.close()
            raise ExowalkError("hardware.canopen",
                               f"cannot open {self.cc.interface}:{self.cc.channel}: {err}") from None
        try:
            self._setup(canopen)
        except BaseException:
            self.close()
            raise

    def _plant_joints(self):
        from exowalk.hardware.sim_drive import PlantJoints
        from exowalk.sim.plant import MujocoPlant

        cfg = self.plant_cfg
        if abs(1.0 / cfg.control.rate_hz - self.period) > 1e-12:
            raise ExowalkError("hardware.period", f"{self.period:g} s must equal 1/control.rate_hz = "
                               f"{1.0 / cfg.control.rate_hz:g} s for drives that carry the MuJoCo leg")
        self.plant = MujocoPlant(cfg)
        zero = np.zeros(N_JOINTS)
        for w in (1.0, 0.5):  # throwaway steps: MuJoCo's first mj_step is slow, each push kernel compiles
            self.plant.reset(self.q0)
            self.plant.gait_weight = w
            self.plant.apply(zero)
            self.plant.advance()
        self.plant.gait_weight = 1.0
        self.plant.reset(self.q0)
        return PlantJoints(self.plant, self.hw.drive.polarity)

    def set_gait_weight(self, w: float, t_gait: float | None = None) -> None:
        """Drives that carry the MuJoCo leg: its periodic D(t) follows the session, as the ``sim``
        backend's (:meth:`~exowalk.hardware.sim_backend.SimBus.set_gait_weight`); real drives:
        nothing."""
        if self.plant is None:
            return
        self.plant.gait_weight = min(max(float(w), 0.0), 1.0)
        if t_gait is not None and t_gait >= 0.0:
            self.plant.gait_tick = int(round(t_gait / self.period))

    def _setup(self, canopen) -> None:
        net = self.network
        net.nmt.state = "PRE-OPERATIONAL"  # broadcast
        self._index = {nid: j for j, nid in enumerate(self.ids)}
        for j, nid in enumerate(self.ids):
            node = canopen.RemoteNode(nid, canopen.ObjectDictionary())
            net.add_node(node)
            self.nodes.append(node)
            dev = self._sdo_read(node, 0x1000, 0, "I")
            if dev & 0xFFFF != 402:
                raise ExowalkError(f"hardware.canopen node {nid}", f"is not a CiA-402 drive (device type 0x{dev:08X})")
            rated = self._sdo_read(node, c4.RATED_TORQUE, 0, "I") * 1e-3
            if abs(rated - self.hw.drive.rated_torque) > 1e-3 * max(rated, 1e-9) + 5e-4:
                raise ExowalkError("hardware.drive.rated_torque",
                                   f"{self.hw.drive.rated_torque:g} N m but node {nid} reports {rated:g} N m (0x6076)")
            self._sdo_write(node, 0x1006, 0, "I", int(round(self.period * 1e6)))
            self._sdo_write(node, 0x1017, 0, "H", self.cc.heartbeat_ms)
            self._map_pdo(node, 0x1400, 0x1600, 0x200 + nid, RPDO1_MAP)
            self._map_pdo(node, 0x1800, 0x1A00, 0x180 + nid, TPDO1_MAP)
            self._map_pdo(node, 0x1801, 0x1A01, 0x280 + nid, TPDO2_MAP)
            self._sdo_write(node, c4.TARGET_TORQUE, 0, "h", 0)
            self._sdo_write(node, c4.MODES_OF_OPERATION, 0, "b", c4.MODE_CST)
            self._sw[j] = self._sdo_read(node, c4.STATUSWORD, 0, "H")
            self._pos[j] = self._sdo_read(node, c4.POSITION_ACTUAL, 0, "i")
            self._hb[j] = time.monotonic()
            net.subscribe(0x180 + nid, self._on_tpdo1)
            net.subscribe(0x280 + nid, self._on_tpdo2)
            net.subscribe(0x080 + nid, self._on_emcy)
            net.subscribe(0x700 + nid, self._on_heartbeat)
        net.nmt.state = "OPERATIONAL"
        import can

        self._msgs = [can.Message(arbitration_id=0x200 + nid, data=bytes(5), is_extended_id=False) for nid in self.ids]
        self._sync = can.Message(arbitration_id=0x080, data=b"", is_extended_id=False)
        self._bus = net.bus

    # -- callbacks (notifier thread) ----------------------------------------------------------
    def _on_tpdo1(self, cob, data, ts) -> None:
        j = self._index[cob & 0x7F]
        sw, pos, trq = _TPDO1.unpack_from(data)
        with self._sample_lock:  # a read sees a sample and its count together
            self._sw[j], self._pos[j], self._trq[j] = sw, pos, trq
            self._seq[j] += 1

    def _on_tpdo2(self, cob, data, ts) -> None:
        j = self._index[cob & 0x7F]
        self._vel[j], self._di[j] = _TPDO2.unpack_from(data)

    def _on_emcy(self, cob, data, ts) -> None:
        if len(data) >= 2:
            self._emcy[self._index[cob & 0x7F]] = data[0] | (data[1] << 8)

    def _on_heartbeat(self, cob, data, ts) -> None:
        self._hb[self._index[cob & 0x7F]] = time.monotonic()

    # -- JointBus -------------------------------------------------------------------------------
    def _exchange(self) -> None:
        for j, m in enumerate(self._msgs):
            m.data[:] = _RPDO1.pack(int(self._cw[j]), int(self._permille[j]), c4.MODE_CST)
            self._bus.send(m)
        self._bus.send(self._sync)
        self.syncs_sent += 1

    def enable(self, timeout: float = 2.0) -> None:
        self.drive_to(c4.State.OPERATION_ENABLED, timeout)
        self._state_cw = c4.CW_ENABLE_OPERATION
        self._cw[:] = c4.CW_ENABLE_OPERATION
        self._seen[:] = self._seq

    def read(self, out: JointState) -> JointState:
        # fresh: a TPDO1 arrived since the last read; periods: how many did. Each answers one
        # SYNC, so a late sample read fresh and a punctual one right behind it (two frames by
        # the next read) lie two periods apart although no read was stale. Under the lock: a
        # TPDO1 landing between the copy of the position and that of its count would
        # otherwise pass an old position as fresh and the new one as stale.
        with self._sample_lock:
            self.scaling.position(self._pos, out=out.q)
            self.scaling.torque(self._trq, out=out.tau)
            np.subtract(self._seq, self._seen, out=out.periods)
            self._seen[:] = self._seq
        np.greater(out.periods, 0, out=out.fresh)
        np.maximum(out.periods, 1, out=out.periods)
        self.scaling.velocity(self._vel, out=out.dq)
        now = time.monotonic()
        np.less(now - self._hb, self.cc.heartbeat_timeout_ms * 1e-3, out=out.alive)
        sw = self._sw
        c4.statusword_flags(sw, out.fault, out.enabled)
        out.fault |= self._emcy != 0  # or an EMCY not yet reset (it comes without waiting for a SYNC)
        out.error_code[:] = np.where(out.fault, self._emcy, 0)
        out.estop = bool(((self._di & c4.DI_ESTOP) != 0).any())
        self._read_inputs(out)
        return out

    def inject_drill(self, kind: str, joint: int, count: int, glitch: float) -> None:
        """A fault drill (exowalk.hardware.faults) injected into the simulated drive of ``joint``;
        ``glitch`` [rad] is an encoder glitch's size."""
        if self.sim is None:
            raise ExowalkError("hardware.sim_faults", "fault drills need the simulated drives (interface 'virtual')")
        counts = int(round(glitch / abs(self.scaling.rad_per_count[joint])))
        self.sim.inject(self.ids[joint], {"drop_frames": "drop_tpdo"}.get(kind, kind), count, size=counts,
                        at_sync=self.syncs_sent + 1)  # the answer to the next SYNC is the first hit

    def press_input(self, joint: int, bit: int, hold_s: float, after_s: float = 0.0) -> None:
        """Press digital input ``bit`` (0x60FD) of ``joint``'s simulated drive: from the SYNC
        ``after_s`` [s] after the next one, held ``hold_s`` [s] (whole periods, at least one).
        A crutch button for the tests and rehearsals (:mod:`exowalk.hardware.inputs`)."""
        if self.sim is None:
            raise ExowalkError("hardware.buttons", "pressing a drive's input needs the simulated drives "
                               "(interface 'virtual')")
        start = self.syncs_sent + 1 + int(round(after_s / self.period))
        self.sim.press(self.ids[joint], bit, max(1, int(round(hold_s / self.period))), at_sync=start)

    @property
    def _pause(self) -> float:
        return max(self.period, 0.002)

    def _connected(self) -> bool:
        return self.network is not None and bool(self.nodes)

    def close(self) -> None:
        if self.network is not None:
            try:
                if self.nodes:
                    self.disable()
                    self.network.nmt.state = "PRE-OPERATIONAL"
            except Exception:
                pass
            self.network.disconnect()
            self.network = None
        if self.sim is not None:
            self.sim.stop()
            self.sim = None
