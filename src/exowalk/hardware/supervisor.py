"""Safety supervisor: between the controller and the bus, every cycle, always on.

States (``SafetyState``) and transitions::

    OK ──(trip with trustworthy sensors)──► DAMPING ──(safe_damp_time elapsed,
     │                                         │       or a sensor/drive trip)──► OFF
     └──(trip of a sensor or a drive)─────────────────────────────────────────► OFF

OK
    The controller's torque passes, plus the soft-limit wall, clamped per joint to
    ``torque_limit``.
DAMPING (safe state 1)
    ``tau = clip(-D dq, +-safe_torque)``: the joints are braked by viscous damping so the wearer
    is lowered, not dropped. Used when the measurements can still be trusted.
OFF (safe state 2, terminal)
    ``tau = 0`` and the bus is asked for the drives' own quick stop; afterwards the loop
    disables the drives. Used when a sensor or a drive cannot be trusted (damping on a bad
    velocity could push), and after DAMPING has lasted ``safe_damp_time``.

Only :meth:`Supervisor.reset` (an operator's act, never automatic) goes back to OK.

Every trip acts in the cycle it is detected in: the torque :meth:`step` returns in that
cycle is already the safe state's. The first trip's reason, joint, value and limit are kept
(``trip``, ``trip_joint``, ``trip_value``, ``trip_limit``) and every trip is appended to
``events``. ``fired`` is a bit mask (``1 << Trip``) of the checks that fired this cycle.

Checks, in order (the first one that fires names the trip):

=================  ==============================================================  =======
trip               condition                                                        state
=================  ==============================================================  =======
ESTOP              e-stop requested (signal, key) or the bus's e-stop input          DAMPING
LOOP_WATCHDOG      gap between cycle starts > ``watchdog_periods`` periods          DAMPING
OVERRUN            more than ``max_consecutive_overruns`` overruns in a row          DAMPING
DRIVE_FAULT        a drive reports a fault, or left Operation enabled while armed    OFF
DRIVE_LOST         a drive is not heard from (heartbeat)                             OFF
STALE_DATA         no fresh sample for ``stale_cycles`` cycles in a row              OFF
SENSOR_NAN         q or dq is NaN or infinite                                        OFF
ENCODER_JUMP       ``|q_k - q_(k-1)| > jump_limit``                                  OFF
ENCODER_STUCK      q bit-identical ``stuck_cycles`` fresh samples while ``|dq_ref| > stuck_speed``  OFF
POSITION_LIMIT     q outside ``[q_min, q_max]``                                      DAMPING
VELOCITY_LIMIT     ``|dq| > velocity_limit``                                         DAMPING
TRACKING_ERROR     ``|q - q_ref| > tracking_error_limit``                            DAMPING
COMMAND_NAN        the controller's torque is NaN or infinite                        DAMPING
=================  ==============================================================  =======

Soft position limits: inside the zone of width ``soft_zone`` next to each limit, a wall
``k * penetration`` pushes back and a damper ``-b * dq`` resists motion toward the limit.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numba import njit

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware.bus import JointState
from exowalk.joints import JOINTS, N_JOINTS
from exowalk.planning.trajectory import Reference


class SafetyState(enum.IntEnum):
    OK = 0
    DAMPING = 1
    OFF = 2


class Trip(enum.IntEnum):
    NONE = 0
    ESTOP = 1
    LOOP_WATCHDOG = 2
    OVERRUN = 3
    DRIVE_FAULT = 4
    DRIVE_LOST = 5
    STALE_DATA = 6
    SENSOR_NAN = 7
    ENCODER_JUMP = 8
    ENCODER_STUCK = 9
    POSITION_LIMIT = 10
    VELOCITY_LIMIT = 11
    TRACKING_ERROR = 12
    COMMAND_NAN = 13


# Trips after which measurements cannot be trusted: straight to OFF.
UNTRUSTED = frozenset(
    {Trip.DRIVE_FAULT, Trip.DRIVE_LOST, Trip.STALE_DATA, Trip.SENSOR_NAN, Trip.ENCODER_JUMP,
     Trip.ENCODER_STUCK}
)


@dataclass(frozen=True)
class TripEvent:
    cycle: int
    t: float
    reason: str
    joint: str
    value: float
    limit: float
    state: str


# -- the checks as one numba kernel (the Python method ``Supervisor._checks_py`` is the reference
# implementation; the tests compare the two on random states) -------------------------------------
S_ESTOP, S_GAP, S_GAPMAX, S_OVR, S_CONSEC, S_MAXOVR, S_ARMED, S_JUMP, S_STUCKV, S_STUCKN, S_STALEN, S_TRACK = range(12)


@njit(cache=True)
def _check_kernel(q, dq, fresh, fault, alive, enabled, error_code, ref_q, ref_dq, tau_cmd,
                  q_prev, stuck, stale, q_min, q_max, v_max, e_max, scal, first):
    """All checks of one cycle in the module docstring's order; returns (fired, finite) and
    writes the first trip's (reason, joint, value, limit) into ``first``."""
    n = q.shape[0]
    fired = 0
    have = False
    first[0] = 0.0
    # e-stop, loop watchdog, overruns
    if scal[S_ESTOP] != 0.0:
        fired |= 1 << 1
        if not have:
            first[0], first[1], first[2], first[3] = 1.0, -1.0, 1.0, 0.0
            have = True
    if scal[S_GAP] > scal[S_GAPMAX]:
        fired |= 1 << 2
        if not have:
            first[0], first[1], first[2], first[3] = 2.0, -1.0, scal[S_GAP], scal[S_GAPMAX]
            have = True
    if scal[S_OVR] != 0.0:
        fired |= 1 << 3
        if not have:
            first[0], first[1], first[2], first[3] = 3.0, -1.0, scal[S_CONSEC], scal[S_MAXOVR]
            have = True
    # drives
    jf = -1
    for j in range(n):
        if fault[j]:
            jf = j
            break
    if jf < 0 and scal[S_ARMED] != 0.0:
        for j in range(n):
            if not enabled[j]:
                jf = j
                break
    if jf >= 0:
        fired |= 1 << 4
        if not have:
            first[0], first[1], first[2], first[3] = 4.0, jf, error_code[jf], 0.0
            have = True
    for j in range(n):
        if not alive[j]:
            fired |= 1 << 5
            if not have:
                first[0], first[1], first[2], first[3] = 5.0, j, 0.0, 0.0
                have = True
            break
    # freshness
    js = -1
    for j in range(n):
        if fresh[j]:
            stale[j] = 0
        else:
            stale[j] += 1
        if js < 0 and stale[j] >= scal[S_STALEN]:
            js = j
    if js >= 0:
        fired |= 1 << 6
        if not have:
            first[0], first[1], first[2], first[3] = 6.0, js, stale[js], scal[S_STALEN]
            have = True
    # sensor sanity
    finite = True
    jn = -1
    for j in range(n):
        if not (np.isfinite(q[j]) and np.isfinite(dq[j])):
            finite = False
            jn = j
            break
    if not finite:
        fired |= 1 << 7
        if not have:
            v = q[jn] if not np.isfinite(q[jn]) else dq[jn]
            first[0], first[1], first[2], first[3] = 7.0, jn, v, 0.0
            have = True
    else:
        jj = -1
        jst = -1
        dj = 0.0
        for j in range(n):
            d = abs(q[j] - q_prev[j])
            if jj < 0 and d > scal[S_JUMP] and fresh[j]:
                jj = j
                dj = d
            if fresh[j]:  # a held (stale) sample is not a stuck encoder
                if d == 0.0 and abs(ref_dq[j]) > scal[S_STUCKV]:
                    stuck[j] += 1
                else:
                    stuck[j] = 0
            if jst < 0 and stuck[j] >= scal[S_STUCKN]:
                jst = j
            q_prev[j] = q[j]
        if jj >= 0:
            fired |= 1 << 8
            if not have:
                first[0], first[1], first[2], first[3] = 8.0, jj, dj, scal[S_JUMP]
                have = True
        if jst >= 0:
            fired |= 1 << 9
            if not have:
                first[0], first[1], first[2], first[3] = 9.0, jst, q[jst], scal[S_STUCKN]
                have = True
        for j in range(n):
            if q[j] < q_min[j]:
                fired |= 1 << 10
                if not have:
                    first[0], first[1], first[2], first[3] = 10.0, j, q[j], q_min[j]
                    have = True
                break
        for j in range(n):
            if q[j] > q_max[j]:
                fired |= 1 << 10
                if not have:
                    first[0], first[1], first[2], first[3] = 10.0, j, q[j], q_max[j]
                    have = True
                break
        for j in range(n):
            if abs(dq[j]) > v_max[j]:
                fired |= 1 << 11
                if not have:
                    first[0], first[1], first[2], first[3] = 11.0, j, dq[j], v_max[j]
                    have = True
                break
        if scal[S_TRACK] != 0.0:
            for j in range(n):
                if abs(q[j] - ref_q[j]) > e_max[j]:
                    fired |= 1 << 12
                    if not have:
                        first[0], first[1], first[2], first[3] = 12.0, j, q[j] - ref_q[j], e_max[j]
                        have = True
                    break
    for j in range(n):
        if not np.isfinite(tau_cmd[j]):
            fired |= 1 << 13
            if not have:
                first[0], first[1], first[2], first[3] = 13.0, j, tau_cmd[j], 0.0
                have = True
            break
    return fired, finite


@njit(cache=True)
def _output_kernel(state, q, dq, tau_cmd, finite, tau_max, q_min, q_max, zone, k_wall, b_wall,
                   D, safe_tau, tau):
    """The torque of the state (module docstring); returns (sat_mask, soft_mask)."""
    n = q.shape[0]
    sat = 0
    soft = 0
    if state == 0:
        for j in range(n):
            t = tau_cmd[j]
            pen = q[j] - (q_max[j] - zone)
            if pen > 0.0:
                soft |= 1 << j
                t -= k_wall * pen
                if dq[j] > 0.0:
                    t -= b_wall * dq[j]
            pen = (q_min[j] + zone) - q[j]
            if pen > 0.0:
                soft |= 1 << j
                t += k_wall * pen
                if dq[j] < 0.0:
                    t -= b_wall * dq[j]
            if t > tau_max[j]:
                t = tau_max[j]
                sat |= 1 << j
            elif t < -tau_max[j]:
                t = -tau_max[j]
                sat |= 1 << j
            tau[j] = t
    elif state == 1 and finite:
        for j in range(n):
            t = -D[j] * dq[j]
            tau[j] = min(safe_tau, max(-safe_tau, t))
    else:
        for j in range(n):
            tau[j] = 0.0
    for j in range(n):
        if not np.isfinite(tau[j]):
            for i in range(n):
                tau[i] = 0.0
            break
    return sat, soft


class Supervisor:
    """See the module docstring. ``step`` returns the torque to send (an owned array)."""

    def __init__(self, cfg: HardwareConfig, fast: bool = True):
        self.fast = fast  # the numba kernels; False: the Python reference implementation
        s = cfg.safety
        self.period = cfg.period
        self.max_overruns = cfg.max_consecutive_overruns
        self.tau_max = np.array(s.torque_limit)
        self.q_min = np.array(s.q_min)
        self.q_max = np.array(s.q_max)
        self.zone = s.soft_zone
        self.k_wall = s.soft_stiffness
        self.b_wall = s.soft_damping
        self.v_max = np.array(s.velocity_limit)
        self.e_max = np.array(s.tracking_error_limit)
        self.jump = s.jump_limit
        self.stuck_cycles = s.stuck_cycles
        self.stuck_speed = s.stuck_speed
        self.stale_cycles = s.stale_cycles
        self.gap_max = s.watchdog_periods * cfg.period
        self.D = np.array(s.safe_damping)
        self.safe_tau = s.safe_torque
        self.damp_time = s.safe_damp_time
        n = N_JOINTS
        self._tau = np.zeros(n)
        self._tmp = np.zeros(n)
        self._tmp2 = np.zeros(n)
        self._q_prev = np.full(n, np.nan)
        self._stuck = np.zeros(n, dtype=np.int64)
        self._stale = np.zeros(n, dtype=np.int64)
        self._b = np.zeros(n, dtype=bool)
        self._scal = np.zeros(12)
        self._scal[S_GAPMAX] = self.gap_max
        self._scal[S_MAXOVR] = self.max_overruns
        self._scal[S_JUMP] = self.jump
        self._scal[S_STUCKV] = self.stuck_speed
        self._scal[S_STUCKN] = self.stuck_cycles
        self._scal[S_STALEN] = self.stale_cycles
        self._firstbuf = np.zeros(4)
        self.events: list[TripEvent] = []
        self.estop_request = False  # set from a signal handler or a key reader thread
        self.armed = False  # drives expected in Operation enabled
        self.reset()
        if fast:  # compile (or load from the cache) now, not in the loop's first cycle
            self.step(0, 0.0, 0.0, False, JointState(), Reference(), self._tau)
            self.events.clear()
            self.reset()

    # -- state ----------------------------------------------------------------------------
    def reset(self) -> None:
        """Operator reset: back to OK, all counters cleared (never called automatically)."""
        self.state = SafetyState.OK
        self.trip = Trip.NONE
        self.trip_joint = -1
        self.trip_value = 0.0
        self.trip_limit = 0.0
        self.trip_t = 0.0
        self.fired = 0
        self.sat_mask = 0
        self.soft_mask = 0
        self.estop_request = False
        self._q_prev[:] = np.nan
        self._stuck[:] = 0
        self._stale[:] = 0
        self._last_start: float | None = None
        self._consecutive_overruns = 0
        self._overrun_trip = False
        self.check_tracking = True  # the loop turns it off for the intentional stop fade
        self.wants_quick_stop = False

    @property
    def safe(self) -> bool:
        """True in a safe state (DAMPING or OFF)."""
        return self.state != SafetyState.OK

    def request_estop(self) -> None:
        self.estop_request = True

    def request_overrun_trip(self) -> None:
        """The ``stop`` overrun policy: trip OVERRUN at the next step."""
        self._overrun_trip = True

    # -- the cycle ------------------------------------------------------------------------
    def _fire(self, reason: Trip, joint: int, value: float, limit: float) -> None:
        self.fired |= 1 << int(reason)
        if self._first is None:
            self._first = (reason, joint, value, limit)

    def _first_joint(self, mask: np.ndarray) -> int:
        return int(np.argmax(mask))

    def step(self, cycle: int, t: float, start: float, overrun: bool, meas: JointState,
             ref: Reference, tau_cmd: np.ndarray) -> np.ndarray:
        """Check everything, update the state, return the torque to send this cycle.

        ``start`` is the cycle's start on the loop's monotonic clock [s]; ``overrun`` tells
        whether the previous cycle overran.
        """
        self.fired = 0
        self._first = None
        q, dq, b, tmp = meas.q, meas.dq, self._b, self._tmp
        if self.fast:
            sc = self._scal
            sc[S_ESTOP] = self.estop_request or meas.estop
            sc[S_GAP] = 0.0 if self._last_start is None else start - self._last_start
            self._last_start = start
            self._consecutive_overruns = self._consecutive_overruns + 1 if overrun else 0
            sc[S_OVR] = self._consecutive_overruns > self.max_overruns or self._overrun_trip
            sc[S_CONSEC] = self._consecutive_overruns
            sc[S_ARMED] = self.armed
            sc[S_TRACK] = self.state == SafetyState.OK and self.check_tracking
            fired, finite = _check_kernel(q, dq, meas.fresh, meas.fault, meas.alive, meas.enabled,
                                          meas.error_code, ref.q, ref.dq, tau_cmd, self._q_prev,
                                          self._stuck, self._stale, self.q_min, self.q_max, self.v_max,
                                          self.e_max, sc, self._firstbuf)
            self.fired = fired
            if fired:
                fb = self._firstbuf
                self._first = (Trip(int(fb[0])), int(fb[1]), float(fb[2]), float(fb[3]))
            return self._transition(cycle, t, q, dq, tau_cmd, finite)
        return self._checks_py(cycle, t, start, overrun, meas, ref, tau_cmd)

    def _checks_py(self, cycle, t, start, overrun, meas, ref, tau_cmd) -> np.ndarray:
        """The reference implementation of the checks (the kernel must agree with it)."""
        q, dq, b, tmp = meas.q, meas.dq, self._b, self._tmp

        # e-stop
        if self.estop_request or meas.estop:
            self._fire(Trip.ESTOP, -1, 1.0, 0.0)
        # loop watchdog and overruns
        if self._last_start is not None:
            gap = start - self._last_start
            if gap > self.gap_max:
                self._fire(Trip.LOOP_WATCHDOG, -1, gap, self.gap_max)
        self._last_start = start
        self._consecutive_overruns = self._consecutive_overruns + 1 if overrun else 0
        if self._consecutive_overruns > self.max_overruns or self._overrun_trip:
            self._fire(Trip.OVERRUN, -1, float(self._consecutive_overruns), float(self.max_overruns))
        # drives
        if meas.fault.any():
            j = self._first_joint(meas.fault)
            self._fire(Trip.DRIVE_FAULT, j, float(meas.error_code[j]), 0.0)
        elif self.armed and not meas.enabled.all():
            np.logical_not(meas.enabled, out=b)
            self._fire(Trip.DRIVE_FAULT, self._first_joint(b), float(meas.error_code[self._first_joint(b)]), 0.0)
        if not meas.alive.all():
            np.logical_not(meas.alive, out=b)
            self._fire(Trip.DRIVE_LOST, self._first_joint(b), 0.0, 0.0)
        # freshness
        self._stale += 1
        self._stale[meas.fresh] = 0
        np.greater_equal(self._stale, self.stale_cycles, out=b)
        if b.any():
            j = self._first_joint(b)
            self._fire(Trip.STALE_DATA, j, float(self._stale[j]), float(self.stale_cycles))
        # sensor sanity
        finite = np.isfinite(q).all() and np.isfinite(dq).all()
        if not finite:
            np.isfinite(q, out=b)
            b &= np.isfinite(dq)
            np.logical_not(b, out=b)
            j = self._first_joint(b)
            self._fire(Trip.SENSOR_NAN, j, float(q[j]) if not np.isfinite(q[j]) else float(dq[j]), 0.0)
        else:
            np.subtract(q, self._q_prev, out=tmp)
            np.abs(tmp, out=tmp)
            np.greater(tmp, self.jump, out=b)  # NaN (first cycle) compares False
            b &= meas.fresh
            if b.any():
                j = self._first_joint(b)
                self._fire(Trip.ENCODER_JUMP, j, float(tmp[j]), self.jump)
            np.equal(tmp, 0.0, out=b)
            np.abs(ref.dq, out=self._tmp2)
            b &= self._tmp2 > self.stuck_speed
            fr = meas.fresh
            self._stuck[fr & b] += 1  # a held (stale) sample is not a stuck encoder
            self._stuck[fr & ~b] = 0
            np.greater_equal(self._stuck, self.stuck_cycles, out=b)
            if b.any():
                j = self._first_joint(b)
                self._fire(Trip.ENCODER_STUCK, j, float(q[j]), float(self.stuck_cycles))
            self._q_prev[:] = q
            # limits
            np.less(q, self.q_min, out=b)
            if b.any():
                j = self._first_joint(b)
                self._fire(Trip.POSITION_LIMIT, j, float(q[j]), float(self.q_min[j]))
            np.greater(q, self.q_max, out=b)
            if b.any():
                j = self._first_joint(b)
                self._fire(Trip.POSITION_LIMIT, j, float(q[j]), float(self.q_max[j]))
            np.abs(dq, out=tmp)
            np.greater(tmp, self.v_max, out=b)
            if b.any():
                j = self._first_joint(b)
                self._fire(Trip.VELOCITY_LIMIT, j, float(dq[j]), float(self.v_max[j]))
            if self.state == SafetyState.OK and self.check_tracking:
                np.subtract(q, ref.q, out=tmp)
                np.abs(tmp, out=tmp)
                np.greater(tmp, self.e_max, out=b)
                if b.any():
                    j = self._first_joint(b)
                    self._fire(Trip.TRACKING_ERROR, j, float(q[j] - ref.q[j]), float(self.e_max[j]))
        if not np.isfinite(tau_cmd).all():
            np.isfinite(tau_cmd, out=b)
            np.logical_not(b, out=b)
            j = self._first_joint(b)
            self._fire(Trip.COMMAND_NAN, j, float(tau_cmd[j]), 0.0)

        return self._transition(cycle, t, q, dq, tau_cmd, finite)

    def _transition(self, cycle, t, q, dq, tau_cmd, finite) -> np.ndarray:
        if self._first is not None:
            to_off = any((self.fired >> int(r)) & 1 for r in UNTRUSTED)
            if self.state == SafetyState.OK:
                self.trip, self.trip_joint, self.trip_value, self.trip_limit = self._first
                self.trip_t = t
                self._enter(SafetyState.OFF if to_off else SafetyState.DAMPING, cycle, t, self._first)
            elif self.state == SafetyState.DAMPING and to_off:
                reason = next(r for r in sorted(UNTRUSTED) if (self.fired >> int(r)) & 1)
                self._enter(SafetyState.OFF, cycle, t, (reason, -1, float("nan"), 0.0))
        if self.state == SafetyState.DAMPING and t - self.trip_t >= self.damp_time:
            self._enter(SafetyState.OFF, cycle, t, ("damp_time_elapsed", -1, t - self.trip_t, self.damp_time))
        return self._output(q, dq, tau_cmd, finite)

    def _enter(self, state: SafetyState, cycle: int, t: float, why: tuple) -> None:
        reason, joint, value, limit = why
        self.state = state
        if state == SafetyState.OFF:
            self.wants_quick_stop = True
        name = reason if isinstance(reason, str) else reason.name.lower()
        self.events.append(TripEvent(cycle, t, name, JOINTS[joint] if joint >= 0 else "",
                                     float(value), float(limit), state.name.lower()))

    def _output(self, q, dq, tau_cmd, finite: bool) -> np.ndarray:
        if self.fast:
            self.sat_mask, self.soft_mask = _output_kernel(
                int(self.state), q, dq, tau_cmd, finite, self.tau_max, self.q_min, self.q_max, self.zone,
                self.k_wall, self.b_wall, self.D, self.safe_tau, self._tau)
            return self._tau
        tau, tmp = self._tau, self._tmp
        self.sat_mask = 0
        self.soft_mask = 0
        if self.state == SafetyState.OK:
            tau[:] = tau_cmd
            # soft limits: upper
            np.subtract(q, self.q_max - self.zone, out=tmp)
            np.maximum(tmp, 0.0, out=tmp)
            soft = tmp > 0.0
            tau -= self.k_wall * tmp
            np.maximum(dq, 0.0, out=self._tmp2)
            self._tmp2 *= soft
            tau -= self.b_wall * self._tmp2
            m = soft
            # lower
            np.subtract(self.q_min + self.zone, q, out=tmp)
            np.maximum(tmp, 0.0, out=tmp)
            soft = tmp > 0.0
            tau += self.k_wall * tmp
            np.minimum(dq, 0.0, out=self._tmp2)
            self._tmp2 *= soft
            tau -= self.b_wall * self._tmp2
            m = m | soft
            if m.any():
                self.soft_mask = int(np.dot(m, _BITS))
            np.abs(tau, out=tmp)
            sat = tmp > self.tau_max
            if sat.any():
                self.sat_mask = int(np.dot(sat, _BITS))
                np.clip(tau, -self.tau_max, self.tau_max, out=tau)
        elif self.state == SafetyState.DAMPING and finite:
            np.multiply(self.D, dq, out=tau)
            np.negative(tau, out=tau)
            np.clip(tau, -self.safe_tau, self.safe_tau, out=tau)
        else:
            tau[:] = 0.0
        if not np.isfinite(tau).all():  # belt and braces: never send a non-finite torque
            tau[:] = 0.0
        return tau


_BITS = 1 << np.arange(N_JOINTS)

REFERENCE_HEADROOM = 0.9


def check_reference(traj, cfg: HardwareConfig) -> list[str]:
    """Refuse a reference the supervisor would stop: outside the position limits, or faster than
    ``REFERENCE_HEADROOM`` of the velocity limit, on any joint. Returns warnings for a reference
    that enters a soft-limit zone (the wall then pushes against the controller there)."""
    from exowalk.errors import ExowalkError

    s = cfg.safety
    lo, hi = traj.q.min(axis=0), traj.q.max(axis=0)
    vpk = np.abs(traj.dq).max(axis=0)
    warnings = []
    for j, name in enumerate(JOINTS):
        if lo[j] < s.q_min[j] or hi[j] > s.q_max[j]:
            raise ExowalkError(
                "hardware.safety.q_min/q_max",
                f"the reference moves {name} over [{np.degrees(lo[j]):.1f}, {np.degrees(hi[j]):.1f}] deg, "
                f"beyond its limits [{np.degrees(s.q_min[j]):.1f}, {np.degrees(s.q_max[j]):.1f}] deg",
            )
        if vpk[j] > REFERENCE_HEADROOM * s.velocity_limit[j]:
            raise ExowalkError(
                "hardware.safety.velocity_limit",
                f"the reference moves {name} at up to {vpk[j]:.2f} rad/s, more than "
                f"{REFERENCE_HEADROOM:.0%} of its limit {s.velocity_limit[j]:g} rad/s",
            )
        if lo[j] < s.q_min[j] + s.soft_zone or hi[j] > s.q_max[j] - s.soft_zone:
            warnings.append(f"the reference enters the soft-limit zone of {name} "
                            f"([{np.degrees(lo[j]):.1f}, {np.degrees(hi[j]):.1f}] deg)")
    return warnings

def names_of_mask(mask: int) -> list[str]:
    return [j for i, j in enumerate(JOINTS) if mask >> i & 1]


def names_of_fired(fired: int) -> list[str]:
    return [t.name.lower() for t in Trip if t and fired >> int(t) & 1]
