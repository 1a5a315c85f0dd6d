"""CiA-402 (IEC 61800-7-201) drive profile, host side: written once, used by every transport.

Power drive state machine (statusword 0x6041, bits 0-3, 5, 6)::

    state                   mask   value      controlword (0x6040) that leaves it
    Not ready to switch on  0x4F   0x00       (automatic, transition 1)
    Switch on disabled      0x4F   0x40       Shutdown 0x06 -> Ready to switch on (2)
    Ready to switch on      0x6F   0x21       Switch on 0x07 -> Switched on (3)
    Switched on             0x6F   0x23       Enable operation 0x0F -> Operation enabled (4)
    Operation enabled       0x6F   0x27       Disable op. 0x07 (5), Shutdown 0x06 (8),
                                              Disable voltage 0x00 (9), Quick stop 0x02 (11)
    Quick stop active       0x6F   0x07       Disable voltage (12), Enable op. (16)
    Fault reaction active   0x4F   0x0F       (automatic -> Fault, 14)
    Fault                   0x4F   0x08       Fault reset: rising edge of bit 7 (15)

Transitions 6, 7, 10 go back down (Shutdown / Disable voltage / Quick stop); 13 is any state
-> Fault reaction active on a drive fault. :func:`next_controlword` walks the shortest
path from a decoded state to a target state, one transition per call, so the host never
skips a state.

Cyclic synchronous torque mode is ``modes of operation`` 0x6060 = 10; the target torque
0x6071 (INTEGER16) is in per mille of the motor rated torque 0x6076; the position actual
value 0x6064 (INTEGER32) is in encoder counts and the velocity actual value 0x606C
(INTEGER32) in counts/s times ``velocity_unit``. Through the gear ratio ``N`` (160:1),
``C`` counts per motor turn, polarity ``s`` = +-1 and the homing offset ``c0``::

    q   = s (counts - c0) 2 pi / (C N)          [rad]
    dq  = s v u 2 pi / (C N)                    [rad/s]
    tau = s (permille / 1000) T_rated N eta     [N m at the joint]
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from exowalk.config.hardware import DriveConfig
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS

# -- objects of the profile -------------------------------------------------------------------
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
VELOCITY_ACTUAL = 0x606C
TARGET_TORQUE = 0x6071
MAX_TORQUE = 0x6072
RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
QUICK_STOP_OPTION = 0x605A
DIGITAL_INPUTS = 0x60FD
ERROR_CODE = 0x603F
TARGET_POSITION = 0x607A
MODE_CST = 10
MODE_CSP = 8  # cyclic synchronous position: the drive holds a target position itself
AXIS_OFFSET = 0x800  # a multi-axis drive's axis n has its CiA-402 objects at +n * 0x800
PDO_AXIS_OFFSET = 0x10  # ... and its PDO mappings at 0x1600/0x1A00 + n * 0x10 (ETG.6010)


def axis_object(index: int, axis: int) -> int:
    """The object ``index`` (0x6000..0x67FF) of axis ``axis`` (0 = A, 1 = B ...) of a drive."""
    return index + AXIS_OFFSET * axis if 0x6000 <= index < 0x6800 else index

# Bits of the statusword
SW_FAULT = 1 << 3
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_TARGET_REACHED = 1 << 10
SW_INTERNAL_LIMIT = 1 << 11
# Digital input used as the e-stop input (0x60FD bit 16 is the first manufacturer-specific input)
DI_ESTOP = 1 << 16

# Controlword commands
CW_DISABLE_VOLTAGE = 0x00
CW_QUICK_STOP = 0x02
CW_SHUTDOWN = 0x06
CW_SWITCH_ON = 0x07
CW_DISABLE_OPERATION = 0x07
CW_ENABLE_OPERATION = 0x0F
CW_FAULT_RESET = 0x80

ERROR_CODES: dict[int, str] = {
    0x0000: "no error",
    0x2310: "over-current (continuous)",
    0x3210: "DC link over-voltage",
    0x4310: "drive over-temperature",
    0x8130: "life guard / heartbeat error (host lost)",
    0x8611: "following error",
    0x8700: "SYNC controller error (SYNC lost)",
    0xFF00: "manufacturer-specific",
}


class State(enum.IntEnum):
    NOT_READY_TO_SWITCH_ON = 0
    SWITCH_ON_DISABLED = 1
    READY_TO_SWITCH_ON = 2
    SWITCHED_ON = 3
    OPERATION_ENABLED = 4
    QUICK_STOP_ACTIVE = 5
    FAULT_REACTION_ACTIVE = 6
    FAULT = 7
    UNKNOWN = 8


_DECODE = (
    (0x4F, 0x00, State.NOT_READY_TO_SWITCH_ON),
    (0x4F, 0x40, State.SWITCH_ON_DISABLED),
    (0x6F, 0x21, State.READY_TO_SWITCH_ON),
    (0x6F, 0x23, State.SWITCHED_ON),
    (0x6F, 0x27, State.OPERATION_ENABLED),
    (0x6F, 0x07, State.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, State.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, State.FAULT),
)


def decode_statusword(sw: int) -> State:
    """The drive state a statusword reports."""
    for mask, value, state in _DECODE:
        if sw & mask == value:
            return state
    return State.UNKNOWN


def statusword_flags(sw: np.ndarray, fault: np.ndarray, enabled: np.ndarray) -> None:
    """Per drive, in place: ``fault`` (Fault or Fault reaction active) and ``enabled``
    (Operation enabled) from the statuswords ``sw`` (the masks of ``_DECODE``)."""
    np.equal(sw & 0x4F, 0x08, out=fault)
    fault |= (sw & 0x4F) == 0x0F
    np.equal(sw & 0x6F, 0x27, out=enabled)


def torque_demand(state_cw: int, tau: np.ndarray, scaling: "Scaling", out: np.ndarray) -> None:
    """Target torque [per mille] to send: ``tau`` scaled while the host asks for Operation
    enabled, zero under quick stop or disable (no torque demand then)."""
    if state_cw == CW_ENABLE_OPERATION:
        scaling.permille(tau, out=out)
    else:
        out[:] = 0


def next_controlword(state: State, target: State, last_cw: int = 0) -> int:
    """Controlword for the next single transition from ``state`` toward ``target``.

    Targets: OPERATION_ENABLED (2, 3, 4 or 16), SWITCH_ON_DISABLED (7, 9, 10, 12),
    QUICK_STOP_ACTIVE (11). From FAULT the host must reset first (15): the fault-reset bit
    needs a rising edge, so a fault reset alternates 0x00 and 0x80 with ``last_cw``.
    """
    if state == State.FAULT:
        return CW_DISABLE_VOLTAGE if last_cw & CW_FAULT_RESET else CW_FAULT_RESET
    if state in (State.FAULT_REACTION_ACTIVE, State.NOT_READY_TO_SWITCH_ON, State.UNKNOWN):
        return CW_DISABLE_VOLTAGE  # wait: the drive moves on its own
    if target == State.OPERATION_ENABLED:
        return {
            State.SWITCH_ON_DISABLED: CW_SHUTDOWN,
            State.READY_TO_SWITCH_ON: CW_SWITCH_ON,
            State.SWITCHED_ON: CW_ENABLE_OPERATION,
            State.OPERATION_ENABLED: CW_ENABLE_OPERATION,
            State.QUICK_STOP_ACTIVE: CW_ENABLE_OPERATION,
        }[state]
    if target == State.SWITCH_ON_DISABLED:
        return CW_DISABLE_VOLTAGE
    if target == State.QUICK_STOP_ACTIVE:
        return CW_QUICK_STOP if state == State.OPERATION_ENABLED else CW_DISABLE_VOLTAGE
    if target == State.READY_TO_SWITCH_ON:
        return CW_SHUTDOWN
    if target == State.SWITCHED_ON:
        return CW_SHUTDOWN if state == State.SWITCH_ON_DISABLED else CW_SWITCH_ON
    raise ValueError(f"unsupported target state {target!r}")


# -- scaling ----------------------------------------------------------------------------------
INT16_MAX = 32767


def walk_to(target: State, states: Callable[[], list[State]], controlwords: np.ndarray,
            exchange: Callable[[], None], period: float, timeout: float, field: str,
            names: tuple[str, ...] = JOINTS) -> None:
    """Walk every drive's state machine to ``target``, one transition per exchange.

    Each round reads the drives' states, sets each controlword to the next step toward
    ``target`` (``next_controlword``), exchanges one cycle of process data and waits
    ``period``. Raises ``ExowalkError(field, ...)`` naming the drives that did not get there
    within ``timeout`` seconds. Transport-agnostic: CANopen and EtherCAT both call it.
    """
    t_end = time.monotonic() + timeout
    while True:
        st = states()
        if all(s == target for s in st):
            return
        if time.monotonic() > t_end:
            late = ", ".join(f"{names[j]}: {s.name.lower()}" for j, s in enumerate(st) if s != target)
            raise ExowalkError(field, f"drives did not reach {target.name.lower()} in {timeout:g} s ({late})")
        for j, s in enumerate(st):
            controlwords[j] = next_controlword(s, target, int(controlwords[j]))
        exchange()
        time.sleep(period)


@dataclass(frozen=True, eq=False)
class Scaling:
    """Drive units <-> joint SI units for the six joints (see the module docstring)."""

    rad_per_count: np.ndarray
    zero_counts: np.ndarray
    radps_per_unit: np.ndarray
    nm_per_permille: np.ndarray

    @classmethod
    def from_config(cls, d: DriveConfig) -> "Scaling":
        s = np.array(d.polarity, dtype=np.float64)
        rpc = s * 2.0 * math.pi / (d.counts_per_rev * d.gear_ratio)
        return cls(
            rad_per_count=rpc,
            zero_counts=np.array(d.zero_counts, dtype=np.float64),
            radps_per_unit=rpc * d.velocity_unit,
            nm_per_permille=s * d.rated_torque * d.gear_ratio * d.efficiency / 1000.0,
        )

    def position(self, counts, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(len(self.rad_per_count)) if out is None else out
        np.subtract(counts, self.zero_counts, out=out)
        out *= self.rad_per_count
        return out

    def velocity(self, units, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(len(self.rad_per_count)) if out is None else out
        np.multiply(units, self.radps_per_unit, out=out)
        return out

    def torque(self, permille, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(len(self.rad_per_count)) if out is None else out
        np.multiply(permille, self.nm_per_permille, out=out)
        return out

    def counts(self, q: np.ndarray) -> np.ndarray:
        """Encoder counts for joint angles (what a drive reports), rounded."""
        return np.rint(q / self.rad_per_count + self.zero_counts).astype(np.int64)

    def velocity_units(self, dq: np.ndarray) -> np.ndarray:
        return np.rint(dq / self.radps_per_unit).astype(np.int64)

    def permille(self, tau: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Target torque 0x6071 for joint torques: rounded and clamped to INTEGER16.

        A non-finite torque becomes 0 (never a command); the supervisor has already caught it.
        """
        out = np.empty(len(self.rad_per_count), dtype=np.int64) if out is None else out
        x = np.divide(tau, self.nm_per_permille)
        x[~np.isfinite(x)] = 0.0
        np.clip(np.rint(x), -INT16_MAX, INT16_MAX, out=x)
        out[:] = x
        return out
