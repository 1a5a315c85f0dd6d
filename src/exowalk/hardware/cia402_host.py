"""The host side of CiA-402 that every transport shares (CANopen, EtherCAT).

A transport subclasses :class:`CiA402Host` and provides one cycle of process-data exchange
(``_exchange``: send the controlwords and target torques, receive the statuswords), the pause
between set-up cycles (``_pause`` seconds), whether it has drives to talk to
(``_connected``), and the per-drive arrays ``_sw`` (statuswords), ``_cw`` (controlwords),
``_permille`` (target torques); ``_state_cw`` is the controlword the host asks for in
operation. The state machine itself is ``exowalk.hardware.cia402``.

The process image has one entry per *axis*: the six joints first, then any axes the host
only holds (``extra_axes``, e.g. the paper's two hip yaw joints, held at zero position by
their drives); every axis goes through the state machine together.

Digital inputs: each transport brings every axis's 0x60FD into ``_di`` (CANopen: TPDO2,
EtherCAT: the TxPDO) and a ``read`` ends with :meth:`CiA402Host._read_inputs`: the joints'
words into ``JointState.inputs``, then the watcher's ``sample`` (the crutch buttons'
debounce, :mod:`exowalk.hardware.inputs`), once per cycle on the loop's thread.
"""

from __future__ import annotations

import time

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware import cia402 as c4
from exowalk.hardware.bus import InputWatch, JointState
from exowalk.joints import JOINTS, N_JOINTS


class CiA402Host:
    field = "hardware"  # the config section named in errors
    _pause: float

    def __init__(self, hw: HardwareConfig, extra_axes: tuple[str, ...] = ()):
        """The process-data image of the six joints' drives (+ ``extra_axes``, by name)."""
        self.period = hw.period
        self.scaling = c4.Scaling.from_config(hw.drive)
        self.axis_names = JOINTS + tuple(extra_axes)
        n = len(self.axis_names)
        self._sw = np.zeros(n, dtype=np.int64)  # statuswords
        self._pos = np.zeros(n, dtype=np.int64)  # position actual [counts]
        self._vel = np.zeros(n, dtype=np.int64)  # velocity actual [counts/s]
        self._trq = np.zeros(n, dtype=np.int64)  # torque actual [per mille]
        self._di = np.zeros(n, dtype=np.int64)  # digital inputs
        self._cw = np.full(n, c4.CW_DISABLE_VOLTAGE, dtype=np.int64)  # controlwords
        self._permille = np.zeros(n, dtype=np.int64)  # target torques [per mille]
        self._state_cw = c4.CW_ENABLE_OPERATION
        self._permille_joints = self._permille[:N_JOINTS]  # a view: the joints' torques
        self._di_joints = self._di[:N_JOINTS]  # a view: the joints' digital inputs
        self.input_watch: InputWatch | None = None

    def watch_inputs(self, watch: InputWatch | None) -> None:
        """``watch.sample(state.inputs)`` at the end of every read (None: no more)."""
        self.input_watch = watch

    def _read_inputs(self, out: JointState) -> None:
        """The joints' digital inputs 0x60FD into ``out.inputs``, then to the watcher."""
        out.inputs[:] = self._di_joints
        if self.input_watch is not None:
            self.input_watch.sample(out.inputs)

    def _exchange(self) -> None:  # pragma: no cover - each transport defines it
        raise NotImplementedError

    def _connected(self) -> bool:  # pragma: no cover - each transport defines it
        raise NotImplementedError

    def states(self) -> list[c4.State]:
        return [c4.decode_statusword(int(s)) for s in self._sw]

    def drive_to(self, target: c4.State, timeout: float = 2.0) -> None:
        """Walk every drive's state machine to ``target``, one exchange a transition."""
        self._permille[:] = 0
        c4.walk_to(target, self.states, self._cw, self._exchange, self._pause, timeout, self.field,
                   self.axis_names)

    def write(self, tau: np.ndarray) -> None:
        """Send ``tau`` [N m] as target torque (zero unless operation is asked for), one exchange."""
        c4.torque_demand(self._state_cw, tau, self.scaling, self._permille_joints)
        self._cw[:] = self._state_cw
        self._exchange()

    def quick_stop(self) -> None:
        self._state_cw = c4.CW_QUICK_STOP
        self._permille[:] = 0

    def disable(self) -> None:
        """Disable voltage on every drive (three exchanges, so a lost frame does not matter)."""
        if not self._connected():
            return
        self._state_cw = c4.CW_DISABLE_VOLTAGE
        self._cw[:] = c4.CW_DISABLE_VOLTAGE
        self._permille[:] = 0
        for _ in range(3):
            self._exchange()
            time.sleep(self._pause)
