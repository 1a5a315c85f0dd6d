"""The joint bus: what the loop needs from any backend (sim, mock, CANopen, EtherCAT).

One cycle of the loop is ``read(state) -> controller -> supervisor -> write(tau)``. ``read``
fills a caller-owned :class:`JointState` in place (joint angles [rad], velocities [rad/s],
freshness and drive health); ``write`` commands joint torques [N m] and ends the cycle (on a
field bus it also sends SYNC). ``enable`` brings every drive to *Operation enabled* in cyclic
synchronous torque mode, ``disable`` switches them off, ``quick_stop`` asks each drive for its
own quick-stop reaction (used by the safe state when measurements cannot be trusted).

:class:`MockBus` is an in-process backend with a simple, independent model per joint,
``J ddq = tau - b dq - k (q - q_rest)``, integrated exactly over one period (semi-implicit
Euler), with hooks to inject every sensor and drive fault the supervisor must catch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from exowalk.joints import N_JOINTS


@dataclass(eq=False)
class JointState:
    """Measured state of the joints, filled in place by :meth:`JointBus.read`.

    ``fresh[j]`` is True when joint ``j``'s sample is new since the previous read (a stale
    sample repeats the last fresh one); ``periods[j]``, for a fresh sample, how many periods it
    lies after the previous fresh one, as far as the bus can tell (1 when it cannot: then the
    supervisor counts the stale cycles between them);
    ``fault[j]`` when its drive reports a fault; ``alive[j]`` when its drive is heard from
    (heartbeat); ``enabled[j]`` when it is in *Operation enabled*; ``estop`` is the bus's
    e-stop input (e.g. a drive digital input); ``inputs[j]`` the raw digital inputs of joint
    ``j``'s drive (CiA-402 0x60FD, 32 bits: 0 lower limit, 1 upper limit, 2 home, 16-31 the
    manufacturer's inputs, 16 the e-stop input), as the last sample brought them (0 on a bus
    without drive inputs: ``sim``).
    """

    q: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS))
    dq: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS))
    tau: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS))
    fresh: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS, dtype=bool))
    periods: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS, dtype=np.int64))
    fault: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS, dtype=bool))
    alive: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS, dtype=bool))
    enabled: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS, dtype=bool))
    estop: bool = False
    error_code: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS, dtype=np.int64))
    inputs: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS, dtype=np.uint32))


@runtime_checkable
class InputWatch(Protocol):
    """Something that wants every sample of the drives' digital inputs (the crutch buttons'
    debounce, :class:`exowalk.hardware.inputs.ButtonCommands`). A bus with drive inputs calls
    ``sample(state.inputs)`` at the end of each ``read``, on the loop's thread, once per
    cycle: it must be quick and must not raise."""

    def sample(self, inputs: np.ndarray) -> None:
        ...


@runtime_checkable
class JointBus(Protocol):
    name: str
    period: float

    def open(self) -> None:
        """Connect and configure the drives (no torque yet)."""

    def enable(self, timeout: float = 2.0) -> None:
        """Bring every drive to Operation enabled, torque mode, zero torque."""

    def read(self, out: JointState) -> JointState:
        """Fill ``out`` with the latest measurements."""

    def write(self, tau: np.ndarray) -> None:
        """Command the joint torques [N m]; ends the cycle."""

    def quick_stop(self) -> None:
        """Ask the drives for their quick-stop reaction."""

    def disable(self) -> None:
        """Switch the drives off (no torque)."""

    def close(self) -> None:
        """Release the bus; the drives are left disabled."""


class MockBus:
    """Six independent joints behind ideal drives, stepped by ``write``.

    Fault hooks (for the tests): ``nan_joint``, ``freeze_joint`` (stuck encoder),
    ``jump(j, dq)`` (a jump of the reading), ``stale_joint`` (no fresh sample),
    ``drive_fault_joint``, ``lost_joint`` (heartbeat lost), ``estop_input``; ``inputs`` (one
    0x60FD word per joint: set bits to press a drive's digital inputs) and ``watch_inputs``.
    """

    name = "mock"

    def __init__(self, period: float = 0.001, q0=None, inertia: float = 0.05, damping: float = 0.5,
                 stiffness: float = 0.0):
        self.period = float(period)
        self.J = float(inertia)
        self.b = float(damping)
        self.k = float(stiffness)
        self.q = np.zeros(N_JOINTS) if q0 is None else np.array(q0, dtype=np.float64)
        self.q_rest = self.q.copy()
        self.dq = np.zeros(N_JOINTS)
        self.tau_applied = np.zeros(N_JOINTS)
        self.enabled = False
        self.quick_stopped = False
        self.writes = 0
        self.last_command = np.zeros(N_JOINTS)
        # fault injection
        self.nan_joint: int | None = None
        self.freeze_joint: int | None = None
        self.stale_joint: int | None = None
        self.drive_fault_joint: int | None = None
        self.lost_joint: int | None = None
        self.estop_input = False
        self.inputs = np.zeros(N_JOINTS, dtype=np.uint32)  # the drives' digital inputs 0x60FD
        self.input_watch: InputWatch | None = None
        self._jump = np.zeros(N_JOINTS)
        self._frozen = np.zeros(N_JOINTS)

    # -- fault hooks ----------------------------------------------------------------------
    def jump(self, j: int, dq: float) -> None:
        self._jump[j] += dq

    def watch_inputs(self, watch: InputWatch | None) -> None:
        """``watch.sample(state.inputs)`` after every read (None: no more)."""
        self.input_watch = watch

    # -- JointBus -------------------------------------------------------------------------
    def open(self) -> None:
        pass

    def enable(self, timeout: float = 2.0) -> None:
        self.enabled = True
        self.quick_stopped = False

    def read(self, out: JointState) -> JointState:
        out.q[:] = self.q
        out.q += self._jump
        out.dq[:] = self.dq
        out.tau[:] = self.tau_applied
        out.fresh[:] = True
        out.periods[:] = 1
        out.fault[:] = False
        out.alive[:] = True
        out.enabled[:] = self.enabled
        out.estop = self.estop_input
        out.error_code[:] = 0
        if self.freeze_joint is not None:
            j = self.freeze_joint
            out.q[j] = self._frozen[j]
        else:
            self._frozen[:] = out.q
        if self.nan_joint is not None:
            out.q[self.nan_joint] = np.nan
        if self.stale_joint is not None:
            out.fresh[self.stale_joint] = False
        if self.drive_fault_joint is not None:
            out.fault[self.drive_fault_joint] = True
            out.enabled[self.drive_fault_joint] = False
            out.error_code[self.drive_fault_joint] = 0x2310
        if self.lost_joint is not None:
            out.alive[self.lost_joint] = False
        out.inputs[:] = self.inputs
        if self.input_watch is not None:
            self.input_watch.sample(out.inputs)
        return out

    def write(self, tau: np.ndarray) -> None:
        self.writes += 1
        self.last_command[:] = tau
        if self.enabled and not self.quick_stopped:
            self.tau_applied[:] = tau
        else:
            self.tau_applied[:] = 0.0
        if not np.isfinite(self.tau_applied).all():  # a real drive would fault; keep the model sane
            raise FloatingPointError("non-finite torque reached the mock drive")
        h = self.period
        acc = (self.tau_applied - self.b * self.dq - self.k * (self.q - self.q_rest)) / self.J
        if self.quick_stopped:
            acc = -self.dq / h  # the drive's quick stop brings the motor to rest
        self.dq += h * acc
        self.q += h * self.dq

    def quick_stop(self) -> None:
        self.quick_stopped = True

    def disable(self) -> None:
        self.enabled = False

    def close(self) -> None:
        self.enabled = False
