"""Simulated CiA-402 drives that speak real CANopen frames on a python-can bus.

Each :class:`SimDrive` has its own object dictionary, NMT state, SDO server (expedited
transfers), PDO mapping (read from its 0x1600/0x1A00 entries, as the host wrote them),
CiA-402 power state machine (an implementation of its own, not the host's
``exowalk.hardware.cia402``, so the tests check one against the other), and a motor + joint
behind it: ``J ddq = N eta T_m - b dq``, with the motor torque ``T_m`` the target torque
0x6071 (per mille of the rated torque 0x6076, clamped at 0x6072) in *Operation enabled* and
cyclic synchronous torque (mode 10), the drive's own position loop on 0x607A in cyclic
synchronous position (mode 8), a braking torque in *Quick stop active*, and zero otherwise.
Instead of its own joint a drive can carry the MuJoCo leg (:class:`PlantJoints`). The encoder counts
``q C N / 2 pi`` (rounded) are 0x6064, the velocity 0x606C.

Frames: NMT 0x000, SYNC 0x080, EMCY 0x080+id, TPDO1..2 0x180/0x280+id, RPDO1..2
0x200/0x300+id, SDO 0x580/0x600+id, heartbeat 0x700+id. Synchronous RPDOs are applied at the
next SYNC; the drive then steps its motor one period (0x1006, default 1 ms) and sends its
synchronous TPDOs.

Faults to inject (:meth:`SimDrive.inject`): ``following_error`` (0x8611), ``over_current``
(0x2310), ``lost_heartbeat`` (the heartbeat stops, the drive goes on), ``drop_tpdo`` (the
TPDOs of the next ``n`` SYNCs never come), ``silent`` (nothing at all, a dead drive),
``estop_input`` (digital input 16 of 0x60FD set), ``encoder_glitch`` (the next ``n`` position
samples read ``size`` counts off); the last two can be keyed to a SYNC's number, so that a
drill hits the cycle it names whatever the threads' timing. A drive in Operation enabled whose SYNC stops for
``sync_timeout`` periods faults by itself (0x8700): the drive-side watchdog on the host.

Digital inputs (0x60FD, sent in TPDO2 as the host maps it): :meth:`SimDrive.set_input` sets or
clears one bit now or at a SYNC's number, :meth:`SimDrive.press` holds one for a number of
SYNCs (a crutch button pressed and let go, :mod:`exowalk.hardware.inputs`). An input keyed to
SYNC ``n`` is in the TPDOs that answer SYNC ``n`` (the host's ``n``-th: the host counts the
SYNCs it sends, the drive those it received, from the node's start).

:class:`SimDriveNetwork` serves several drives on one bus with one thread; ``stop()`` joins
it and shuts the bus down (use it as a context manager).
"""

from __future__ import annotations

import math
import struct
import threading
import time

import can
import numpy as np

# Device-side state codes (own numbering, independent of exowalk.hardware.cia402)
NOT_READY, SOD, RTSO, SO, OE, QSA, FRA, FAULT = range(8)
_SW = {  # statusword bits 0-6 of each state, + bit 9 remote; bit 4 voltage enabled where powered
    NOT_READY: 0x0000,
    SOD: 0x0040,
    RTSO: 0x0021,
    SO: 0x0033,
    OE: 0x0037,
    QSA: 0x0017,
    FRA: 0x001F,
    FAULT: 0x0008,
}
STATE_NAMES = {NOT_READY: "not ready", SOD: "switch on disabled", RTSO: "ready to switch on",
               SO: "switched on", OE: "operation enabled", QSA: "quick stop active",
               FRA: "fault reaction active", FAULT: "fault"}

# NMT states as in the heartbeat
NMT_BOOT, NMT_STOPPED, NMT_OPERATIONAL, NMT_PREOP = 0x00, 0x04, 0x05, 0x7F

# object dictionary: (index, sub) -> (struct format, writable, default)
_OD_TEMPLATE: dict[tuple[int, int], tuple[str, bool, int]] = {
    (0x1000, 0): ("I", False, 0x00020192),  # device type: CiA 402 servo drive
    (0x1001, 0): ("B", False, 0),  # error register
    (0x1006, 0): ("I", True, 0),  # communication cycle period [us]
    (0x1017, 0): ("H", True, 0),  # producer heartbeat time [ms]
    (0x603F, 0): ("H", False, 0),  # error code
    (0x6040, 0): ("H", True, 0),  # controlword
    (0x6041, 0): ("H", False, 0),  # statusword
    (0x605A, 0): ("h", True, 2),  # quick stop option code: slow down, then switch on disabled
    (0x6060, 0): ("b", True, 0),  # modes of operation
    (0x6061, 0): ("b", False, 0),  # modes of operation display
    (0x6064, 0): ("i", False, 0),  # position actual value [counts]
    (0x606C, 0): ("i", False, 0),  # velocity actual value [counts/s / unit]
    (0x6071, 0): ("h", True, 0),  # target torque [per mille of rated]
    (0x607A, 0): ("i", True, 0),  # target position [counts] (cyclic synchronous position)
    (0x6072, 0): ("H", True, 3000),  # max torque [per mille]
    (0x6076, 0): ("I", True, 177),  # motor rated torque [mN m]
    (0x6077, 0): ("h", False, 0),  # torque actual value [per mille]
    (0x60FD, 0): ("I", False, 0),  # digital inputs
}
for _n in range(2):
    _OD_TEMPLATE[(0x1400 + _n, 1)] = ("I", True, 0x80000000 | (0x200 + 0x100 * _n))
    _OD_TEMPLATE[(0x1400 + _n, 2)] = ("B", True, 1)
    _OD_TEMPLATE[(0x1800 + _n, 1)] = ("I", True, 0x80000000 | (0x180 + 0x100 * _n))
    _OD_TEMPLATE[(0x1800 + _n, 2)] = ("B", True, 1)
    _OD_TEMPLATE[(0x1600 + _n, 0)] = ("B", True, 0)
    _OD_TEMPLATE[(0x1A00 + _n, 0)] = ("B", True, 0)
    for _s in range(1, 9):
        _OD_TEMPLATE[(0x1600 + _n, _s)] = ("I", True, 0)
        _OD_TEMPLATE[(0x1A00 + _n, _s)] = ("I", True, 0)

# cyclic synchronous position (mode 8): the drive's position loop at the joint, critically
# damped on the drive's own joint (J = 0.5 kg m^2): omega = sqrt(KP / J) = 20 rad/s, KD = 2 sqrt(KP J)
CSP_KP = 200.0  # [N m / rad]
CSP_KD = 20.0  # [N m s / rad]

_ABORT_NO_OBJECT = 0x06020000
_ABORT_NO_SUB = 0x06090011
_ABORT_READ_ONLY = 0x06010002
_ABORT_LENGTH = 0x06070010
_ABORT_CMD = 0x05040001
_ABORT_STATE = 0x08000022
_ABORT_MAPPING = 0x06040041


class SimDrive:
    """One drive (see the module docstring). Frames go out through ``send(arbitration_id, data)``."""

    def __init__(self, node_id: int, send, *, gear_ratio: float = 160.0, counts_per_rev: int = 2000,
                 rated_torque: float = 0.177, efficiency: float = 0.8, velocity_unit: float = 1.0,
                 inertia: float = 0.5, damping: float = 1.0, q0: float = 0.0, zero_counts: int = 0,
                 sync_timeout: int = 100):
        self.id = node_id
        self._send = send
        self.N, self.C, self.eta, self.vu = gear_ratio, counts_per_rev, efficiency, velocity_unit
        self.J, self.b = inertia, damping
        self.zero_counts = zero_counts
        self.sync_timeout = sync_timeout
        self.q0 = q0
        self._rated_default = int(round(rated_torque * 1000))
        self.reset_node()

    # -- node life ----------------------------------------------------------------------------
    def reset_node(self) -> None:
        self.od = {k: v[2] for k, v in _OD_TEMPLATE.items()}
        self._maps: dict[int, tuple] = {}
        self.od[(0x6076, 0)] = self._rated_default
        self.state = SOD  # NOT_READY -> SOD happens at once (transition 1)
        self.nmt = NMT_PREOP
        self.q, self.dq = self.q0, 0.0
        self.tau_motor = 0.0  # [N m] at the motor
        self._last_cw = 0
        self._pending_rpdo: dict[int, bytes] = {}
        self.faults_pending: list[int] = []
        self.heartbeat_on = True
        self.silent = False
        self.drop_tpdo = 0
        self.glitch_n, self.glitch_counts = 0, 0
        self.fault_from = 0
        self.last_sync = None
        self._hb_next = time.monotonic()
        self.sync_count = 0
        self.rpdo_count = 0
        self.history: list[int] = []  # every state the drive went through
        self._input_events: list[tuple[int, int, bool]] = []  # (SYNC number, bit mask, set), in order
        self._update_statusword()
        self._emit(0x700 + self.id, bytes([NMT_BOOT]))

    def _emit(self, cob: int, data: bytes) -> None:
        if not self.silent:
            self._send(cob, data)

    # -- faults ---------------------------------------------------------------------------------
    def inject(self, fault: str, n: int = 1, size: int = 0, at_sync: int | None = None) -> None:
        """Inject ``fault`` now; ``drop_tpdo`` and ``encoder_glitch`` from the SYNC numbered
        ``at_sync`` on (counting every SYNC since the node started; default: the next one)."""
        self.fault_from = self.sync_count + 1 if at_sync is None else at_sync
        if fault == "following_error":
            self._fault(0x8611)
        elif fault == "over_current":
            self._fault(0x2310)
        elif fault == "lost_heartbeat":
            self.heartbeat_on = False
        elif fault == "drop_tpdo":
            self.drop_tpdo += n
        elif fault == "silent":
            self.silent = True
        elif fault == "estop_input":
            self.od[(0x60FD, 0)] |= 1 << 16
        elif fault == "encoder_glitch":
            self.glitch_n, self.glitch_counts = n, size
        else:
            raise ValueError(f"unknown fault {fault!r}")

    def set_input(self, bit: int, on: bool, at_sync: int | None = None) -> None:
        """Set (``on``) or clear digital input ``bit`` (0..31) of 0x60FD: now, or at the SYNC
        numbered ``at_sync``, before that SYNC's TPDOs go out."""
        if not 0 <= bit <= 31:
            raise ValueError(f"0x60FD has bits 0..31, got {bit}")
        if at_sync is None or at_sync <= self.sync_count:
            self._apply_input(1 << bit, on)
            return
        self._input_events.append((int(at_sync), 1 << bit, bool(on)))
        self._input_events.sort(key=lambda e: e[0])  # stable: same-SYNC events keep their order

    def press(self, bit: int, syncs: int, at_sync: int | None = None) -> None:
        """Digital input ``bit`` set from the SYNC ``at_sync`` (default: the next) for ``syncs``
        SYNCs, then cleared: a button held ``syncs`` periods."""
        start = self.sync_count + 1 if at_sync is None else int(at_sync)
        self.set_input(bit, True, start)
        self.set_input(bit, False, start + max(int(syncs), 1))

    def _apply_input(self, mask: int, on: bool) -> None:
        di = self.od[(0x60FD, 0)]
        self.od[(0x60FD, 0)] = (di | mask) if on else (di & ~mask & 0xFFFFFFFF)

    def _due_inputs(self) -> None:
        ev = self._input_events
        while ev and ev[0][0] <= self.sync_count:
            _, mask, on = ev.pop(0)
            self._apply_input(mask, on)

    def _fault(self, code: int) -> None:
        if self.state in (FRA, FAULT):
            return
        self.state = FRA  # transition 13
        self.history.append(FRA)
        self.od[(0x603F, 0)] = code
        self.od[(0x1001, 0)] |= 0x01
        self.tau_motor = 0.0
        self._emit(0x80 + self.id, struct.pack("<HB5x", code, self.od[(0x1001, 0)]))
        self.state = FAULT  # transition 14: the reaction (torque off) is immediate here
        self._update_statusword()

    # -- the power state machine (device side) -------------------------------------------------
    def _controlword(self, cw: int) -> None:
        self.od[(0x6040, 0)] = cw
        rising_reset = (cw & 0x80) and not (self._last_cw & 0x80)
        self._last_cw = cw
        s = self.state
        if s == FAULT:
            if rising_reset:  # transition 15
                self.state = SOD
                self.od[(0x603F, 0)] = 0
                self.od[(0x1001, 0)] = 0
                self._emit(0x80 + self.id, bytes(8))  # EMCY "error reset"
        elif s not in (FRA, NOT_READY):
            enable_voltage = cw & 0x02
            quick_stop_off = cw & 0x04  # bit 2 is active low: 1 = no quick stop
            switch_on = cw & 0x01
            enable_op = cw & 0x08
            shutdown = enable_voltage and quick_stop_off and not switch_on
            cmd_switch_on = enable_voltage and quick_stop_off and switch_on
            if not enable_voltage:  # disable voltage: 7, 9, 10, 12
                self.state = SOD
            elif not quick_stop_off:  # quick stop: 7, 10, 11
                self.state = QSA if s == OE else (s if s == QSA else SOD)
            elif s == SOD and shutdown:
                self.state = RTSO  # 2
            elif s == RTSO and cmd_switch_on:
                self.state = OE if enable_op else SO  # 3 (+4)
            elif s == SO and shutdown:
                self.state = RTSO  # 6
            elif s == SO and cmd_switch_on and enable_op:
                self.state = OE  # 4
            elif s == OE and shutdown:
                self.state = RTSO  # 8
            elif s == OE and cmd_switch_on and not enable_op:
                self.state = SO  # 5
            elif s == QSA and cmd_switch_on and enable_op:
                self.state = OE  # 16 (quick stop option codes 5..8 only in the standard; allowed here)
        if self.state != OE:
            self.tau_motor = 0.0
        self._update_statusword()

    def _update_statusword(self) -> None:
        if not self.history or self.history[-1] != self.state:
            self.history.append(self.state)
        sw = _SW[self.state] | 0x0200  # remote
        if self.state in (OE, QSA, SO, RTSO):
            sw |= 0x0010  # voltage enabled
        self.od[(0x6041, 0)] = sw
        self.od[(0x6061, 0)] = self.od[(0x6060, 0)]

    # -- SDO server -----------------------------------------------------------------------------
    def _abort(self, index: int, sub: int, code: int) -> None:
        self._emit(0x580 + self.id, struct.pack("<BHBI", 0x80, index, sub, code))

    def on_sdo(self, data: bytes) -> None:
        if len(data) < 4:
            return
        cmd = data[0]
        index, sub = struct.unpack_from("<HB", data, 1)
        ccs = cmd >> 5
        key = (index, sub)
        if key not in self.od:
            if any(k[0] == index for k in self.od):
                return self._abort(index, sub, _ABORT_NO_SUB)
            return self._abort(index, sub, _ABORT_NO_OBJECT)
        fmt, writable, _ = _OD_TEMPLATE[key]
        size = struct.calcsize(fmt)
        if ccs == 2:  # initiate upload
            raw = struct.pack("<" + fmt, self.od[key])
            resp = bytes([0x43 | ((4 - size) << 2)]) + struct.pack("<HB", index, sub) + raw.ljust(4, b"\0")
            return self._emit(0x580 + self.id, resp)
        if ccs == 1:  # initiate download
            if not cmd & 0x02:
                return self._abort(index, sub, _ABORT_CMD)  # segmented: not needed for <= 4 bytes
            n = 4 - ((cmd >> 2) & 0x3) if cmd & 0x01 else size
            if n != size:
                return self._abort(index, sub, _ABORT_LENGTH)
            if not writable:
                return self._abort(index, sub, _ABORT_READ_ONLY)
            value = struct.unpack_from("<" + fmt, data, 4)[0]
            err = self._write(key, value)
            if err:
                return self._abort(index, sub, err)
            return self._emit(0x580 + self.id, struct.pack("<BHB4x", 0x60, index, sub))
        return self._abort(index, sub, _ABORT_CMD)

    def _write(self, key: tuple[int, int], value: int) -> int:
        index, sub = key
        if 0x1600 <= index <= 0x1601 or 0x1A00 <= index <= 0x1A01:
            comm = (0x1400 if index < 0x1A00 else 0x1800) + (index & 0xFF)
            if not self.od[(comm, 1)] & 0x80000000:
                return _ABORT_STATE  # mapping may change only while the PDO is disabled
            if sub == 0:
                bits = sum(self.od[(index, s)] & 0xFF for s in range(1, value + 1)) if value <= 8 else 999
                if bits > 64:
                    return _ABORT_MAPPING
            elif value:
                obj = ((value >> 16) & 0xFFFF, (value >> 8) & 0xFF)
                if obj not in _OD_TEMPLATE or struct.calcsize(_OD_TEMPLATE[obj][0]) * 8 != value & 0xFF:
                    return _ABORT_MAPPING
        self.od[key] = value
        if 0x1400 <= index <= 0x1BFF:
            self._maps.clear()
        if key == (0x6040, 0):
            self._controlword(value)
        elif key == (0x6060, 0):
            self._update_statusword()
        return 0

    # -- NMT, PDO, SYNC ------------------------------------------------------------------------
    def on_nmt(self, cs: int) -> None:
        if cs == 0x01:
            self.nmt = NMT_OPERATIONAL
        elif cs == 0x02:
            self.nmt = NMT_STOPPED
        elif cs == 0x80:
            self.nmt = NMT_PREOP
        elif cs in (0x81, 0x82):
            self.reset_node()

    def _mapping(self, index: int) -> tuple[list[tuple[int, int]], struct.Struct]:
        """The objects a PDO mapping names and the struct that packs them (cached: the mapping
        changes only by SDO, which clears the cache)."""
        m = self._maps.get(index)
        if m is None:
            keys = []
            for s in range(1, self.od[(index, 0)] + 1):
                e = self.od[(index, s)]
                keys.append(((e >> 16) & 0xFFFF, (e >> 8) & 0xFF))
            m = self._maps[index] = (keys, struct.Struct("<" + "".join(_OD_TEMPLATE[k][0] for k in keys)))
        return m

    def on_rpdo(self, n: int, data: bytes) -> None:
        if self.nmt != NMT_OPERATIONAL or self.od[(0x1400 + n, 1)] & 0x80000000:
            return
        self.rpdo_count += 1
        if self.od[(0x1400 + n, 2)] <= 240:
            self._pending_rpdo[n] = bytes(data)  # synchronous: applied at the next SYNC
        else:
            self._apply_rpdo(n, data)

    def _apply_rpdo(self, n: int, data: bytes) -> None:
        cw = None
        keys, pack = self._mapping(0x1600 + n)
        for key, v in zip(keys, pack.unpack_from(data)):
            if key == (0x6040, 0):
                cw = v
            else:
                self.od[key] = v
        self.od[(0x6061, 0)] = self.od[(0x6060, 0)]
        if cw is not None:
            self._controlword(cw)

    def on_sync(self, now: float, step: bool = True) -> None:
        """Apply the pending RPDOs; with ``step``, move the own joint one period and answer
        (without, the caller steps the joints and calls :meth:`send_tpdos`)."""
        self.last_sync = now
        self.sync_count += 1
        if self._input_events:
            self._due_inputs()
        if self.nmt != NMT_OPERATIONAL:
            return
        for n, data in sorted(self._pending_rpdo.items()):
            self._apply_rpdo(n, data)
        self._pending_rpdo.clear()
        if step:
            self._step_motor()
            self.send_tpdos()

    def send_tpdos(self) -> None:
        """The synchronous TPDOs of this SYNC (unless dropped), with an encoder glitch if injected."""
        if self.sync_count < self.fault_from:
            pass
        elif self.drop_tpdo > 0:
            self.drop_tpdo -= 1
            return
        glitch = 0
        if self.glitch_n > 0 and self.sync_count >= self.fault_from:
            self.glitch_n -= 1
            glitch = self.glitch_counts
        od = self.od
        for n in range(2):
            if od[(0x1800 + n, 1)] & 0x80000000 or od[(0x1800 + n, 2)] > 240:
                continue
            keys, pack = self._mapping(0x1A00 + n)
            values = [od[k] + glitch if k == (0x6064, 0) else od[k] for k in keys]
            self._emit(od[(0x1800 + n, 1)] & 0x7FF, pack.pack(*values))

    def _step_motor(self) -> None:
        """The drive's own joint model, ``J ddq = N eta T_m - b dq``, one period."""
        h = self.period
        tau = self.motor_torque()
        # semi-implicit Euler, damping implicit
        self.dq = (self.dq + h * tau / self.J) / (1.0 + h * self.b / self.J)
        self.set_joint(self.q + h * self.dq, self.dq)

    @property
    def period(self) -> float:
        return self.od[(0x1006, 0)] * 1e-6 or 1e-3  # 0x1006 [us]

    def motor_torque(self) -> float:
        """The torque the motor puts through the gear this period, ``N eta T_m`` [N m] (drive
        sense): the target torque in Operation enabled, the quick-stop brake, else zero."""
        h = self.period
        rated = self.od[(0x6076, 0)] * 1e-3
        tmax = self.od[(0x6072, 0)]
        if self.state == OE and self.od[(0x6061, 0)] == 10:
            pm = max(-tmax, min(tmax, self.od[(0x6071, 0)]))
            self.tau_motor = pm * 1e-3 * rated
        elif self.state == OE and self.od[(0x6061, 0)] == 8:  # the drive's own position loop
            k = self.C * self.N / (2.0 * math.pi)
            target = (self.od[(0x607A, 0)] - self.zero_counts) / k
            lim = tmax * 1e-3 * rated
            t = (CSP_KP * (target - self.q) - CSP_KD * self.dq) / (self.N * self.eta)
            self.tau_motor = max(-lim, min(lim, t))
        elif self.state == QSA:  # the drive's own quick stop: brake at up to the max torque
            brake = -self.dq * self.J / h / (self.N * self.eta)
            lim = tmax * 1e-3 * rated
            self.tau_motor = max(-lim, min(lim, brake))
            if abs(self.dq) < 1e-3 and self.od[(0x605A, 0)] in (1, 2, 3, 4):
                self.state = SOD  # quick stop done: switch on disabled (option codes 1..4)
                self.tau_motor = 0.0
                self._update_statusword()
        else:
            self.tau_motor = 0.0
        return self.tau_motor * self.N * self.eta

    def set_joint(self, q: float, dq: float) -> None:
        """The joint behind the drive is at ``q`` [rad], ``dq`` [rad/s] (drive sense): encoder
        0x6064, velocity 0x606C and torque actual 0x6077 follow."""
        self.q, self.dq = q, dq
        rated = self.od[(0x6076, 0)] * 1e-3
        k = self.C * self.N / (2.0 * math.pi)
        self.od[(0x6064, 0)] = int(round(self.q * k)) + self.zero_counts
        self.od[(0x606C, 0)] = int(round(self.dq * k / self.vu))
        self.od[(0x6077, 0)] = int(round(self.tau_motor / rated * 1000)) if rated else 0

    def tick(self, now: float) -> None:
        """Time-driven duties: heartbeat, the SYNC watchdog."""
        hb = self.od[(0x1017, 0)]
        if hb and self.heartbeat_on and now >= self._hb_next:
            self._emit(0x700 + self.id, bytes([self.nmt]))
            self._hb_next = now + hb * 1e-3
        period = self.od[(0x1006, 0)] * 1e-6
        if (period and self.state == OE and self.last_sync is not None
                and now - self.last_sync > self.sync_timeout * period):
            self._fault(0x8700)


class PlantJoints:
    """The MuJoCo exoskeleton + wearer (``exowalk.sim.plant.MujocoPlant``) as the joints behind
    simulated drives, one plant period per SYNC (or process-data exchange).

    ``drives[j]`` drives joint ``j`` (exowalk's joint order); ``polarity[j]`` (+-1) is the
    drive's sense against the joint's, as ``hardware.drive.polarity``. Each :meth:`step` takes
    every drive's motor torque, applies them together (the plant saturates them at its drive
    limit, as the ``sim`` backend does), advances the plant one period and sets each drive's
    joint to the plant's measured state."""

    def __init__(self, plant, polarity=None):
        self.plant = plant
        self.polarity = np.ones(len(plant.q)) if polarity is None else np.asarray(polarity, dtype=float)
        self._tau = np.zeros(len(plant.q))

    def place(self, drives) -> None:
        """Each drive's joint where the plant's is (after a reset of the plant)."""
        q, dq, s = self.plant.q, self.plant.dq, self.polarity
        for j, d in enumerate(drives):
            d.set_joint(s[j] * q[j], s[j] * dq[j])

    def step(self, drives) -> None:
        s = self.polarity
        for j, d in enumerate(drives):
            self._tau[j] = s[j] * d.motor_torque() if d.nmt == NMT_OPERATIONAL else 0.0
        self.plant.apply(self._tau)
        self.plant.advance()
        self.place(drives)


class SimDriveNetwork:
    """Simulated drives on one python-can bus, one service thread.

    Without ``plant`` each drive moves its own simple joint; with ``plant`` (a
    :class:`PlantJoints`, drives in ``node_ids`` order = joint order) the drives carry the MuJoCo
    leg: at each SYNC every drive applies its RPDOs, the plant advances one period with all
    their torques, and each drive sends its TPDOs with the plant's new state. ``q0``,
    ``zero_counts`` may be one value or one per drive. ``rt_priority``: the service thread asks
    for SCHED_FIFO at that priority (``rt`` says whether it got it): real drives answer each
    SYNC whatever else the host is doing, and so should these."""

    def __init__(self, channel: str, node_ids, interface: str = "virtual", plant: PlantJoints | None = None,
                 rt_priority: int | None = None, **drive_kw):
        self.bus = can.Bus(interface=interface, channel=channel, receive_own_messages=False)
        self.drives: dict[int, SimDrive] = {}
        self.plant = plant
        per_drive = {k: drive_kw.pop(k) for k in ("q0", "zero_counts") if np.ndim(drive_kw.get(k)) == 1}
        for i, nid in enumerate(node_ids):
            kw = dict(drive_kw)
            for k, v in per_drive.items():
                kw[k] = float(v[i]) if k == "q0" else int(round(v[i]))
            self.drives[nid] = SimDrive(nid, self._send, **kw)
        self._order = list(self.drives.values())
        if plant is not None:
            plant.place(self._order)
        self.rt_priority = rt_priority
        self.rt = "not asked"
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _send(self, cob: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=cob, data=data, is_extended_id=False))

    def start(self) -> "SimDriveNetwork":
        self._thread = threading.Thread(target=self._run, name="exowalk-simdrives", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        if self.rt_priority is not None:  # drives are hardware: the host's load must not starve them
            from exowalk.hardware.realtime import set_fifo

            self.rt = set_fifo(0, self.rt_priority)
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.002)
            now = time.monotonic()
            with self._lock:
                while msg is not None:  # every frame waiting, then the timed duties once
                    if not msg.is_error_frame:
                        self._dispatch(msg.arbitration_id, bytes(msg.data), now)
                    msg = self.bus.recv(timeout=0.0)
                for d in self._order:
                    d.tick(now)

    def _dispatch(self, cob: int, data: bytes, now: float) -> None:
        if cob == 0x000 and len(data) >= 2:
            for nid, d in self.drives.items():
                if data[1] in (0, nid) and not d.silent:
                    d.on_nmt(data[0])
            return
        if cob == 0x080:
            if self.plant is None:
                for d in self._order:
                    if not d.silent:
                        d.on_sync(now)
                return
            for d in self._order:  # the RPDOs of this SYNC, then one plant period for all joints
                if not d.silent:
                    d.on_sync(now, step=False)
            self.plant.step(self._order)
            for d in self._order:
                if not d.silent and d.nmt == NMT_OPERATIONAL:
                    d.send_tpdos()
            return
        if cob & 0x780 == 0x600:
            d = self.drives.get(cob & 0x7F)
            if d is not None and not d.silent:
                d.on_sdo(data)
            return
        for d in self.drives.values():  # RPDOs by the COB-IDs the host configured
            if d.silent:
                continue
            for n in range(2):
                if d.od[(0x1400 + n, 1)] == cob:  # valid (bit 31 clear) and ours
                    d.on_rpdo(n, data)

    def inject(self, node_id: int, fault: str, n: int = 1, size: int = 0, at_sync: int | None = None) -> None:
        """Inject a fault into one drive (thread-safe)."""
        with self._lock:
            self.drives[node_id].inject(fault, n, size, at_sync)

    def set_input(self, node_id: int, bit: int, on: bool, at_sync: int | None = None) -> None:
        """:meth:`SimDrive.set_input` on one drive (thread-safe)."""
        with self._lock:
            self.drives[node_id].set_input(bit, on, at_sync)

    def press(self, node_id: int, bit: int, syncs: int, at_sync: int | None = None) -> None:
        """:meth:`SimDrive.press` on one drive (thread-safe)."""
        with self._lock:
            self.drives[node_id].press(bit, syncs, at_sync)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        self.bus.shutdown()

    def __enter__(self) -> "SimDriveNetwork":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
