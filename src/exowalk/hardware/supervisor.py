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

Freshness. Every sample carries ``fresh[j]``: the drive's process data arrived this cycle. A
stale sample is the last fresh one, held by the bus. Let ``n_j`` be the time since joint
``j``'s last fresh sample ``q_j^f`` in periods: the cycles since it (1 when the previous cycle
was fresh), or more where the bus knows better (``meas.periods``: on CANopen the number of
TPDOs that came since the last read, two for a late sample followed by a punctual one). The
jump check compares a fresh sample with ``q_j^f`` against ``n_j`` periods' worth of motion, so
one late or dropped frame never trips; held samples are neither jumps nor a stuck encoder. More
than ``max_stale_cycles`` stale cycles in a row trip STALE_FEEDBACK, in the cycle of the
``max_stale_cycles + 1``-th. Its default follows the period (:func:`stale_limit`): 19 at 1 ms,
4 at 4 ms.

Checks, in order (the first one that fires names the trip):

=================  ==============================================================  =======
trip               condition                                                        state
=================  ==============================================================  =======
ESTOP              e-stop requested (signal, key) or the bus's e-stop input          DAMPING
LOOP_WATCHDOG      gap between cycle starts > ``watchdog_periods`` periods          DAMPING
OVERRUN            more than ``max_consecutive_overruns`` overruns in a row          DAMPING
DRIVE_FAULT        a drive reports a fault, or left Operation enabled while armed    OFF
DRIVE_LOST         a drive is not heard from (heartbeat)                             OFF
STALE_FEEDBACK     more than ``max_stale_cycles`` stale samples in a row             OFF
SENSOR_NAN         q or dq is NaN or infinite                                        OFF
ENCODER_JUMP       fresh sample: ``|q - q^f| > n jump_limit``                        OFF
ENCODER_STUCK      q identical over ``stuck_cycles`` fresh samples while ``|dq_ref| > stuck_speed``  OFF
POSITION_LIMIT     q outside ``[q_min, q_max]``                                      DAMPING
VELOCITY_LIMIT     ``|dq| > velocity_limit``                                         DAMPING
TRACKING_ERROR     ``|q - q_ref| > tracking_error_limit``                            DAMPING
COMMAND_NAN        the controller's torque is NaN or infinite                        DAMPING
=================  ==============================================================  =======

Soft position limits: inside the zone of width ``soft_zone`` next to each limit, a wall
``k * penetration`` pushes back and a damper ``-b * dq`` resists motion toward the limit.

The checks and the torque shaping are two numba kernels (:func:`check_kernel`,
:func:`output_kernel`); their array layouts are declared once below, next to the functions
that pack them. The tests hold a plain-NumPy reference of both and compare them on random
states (``tests/supervisor_reference.py``).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware.bus import JointState
from exowalk.joints import JOINTS, N_JOINTS
from exowalk.reference import Reference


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
    STALE_FEEDBACK = 6
    SENSOR_NAN = 7
    ENCODER_JUMP = 8
    ENCODER_STUCK = 9
    POSITION_LIMIT = 10
    VELOCITY_LIMIT = 11
    TRACKING_ERROR = 12
    COMMAND_NAN = 13


# Trips after which measurements cannot be trusted: straight to OFF.
UNTRUSTED = frozenset(
    {Trip.DRIVE_FAULT, Trip.DRIVE_LOST, Trip.STALE_FEEDBACK, Trip.SENSOR_NAN, Trip.ENCODER_JUMP,
     Trip.ENCODER_STUCK}
)

def stale_limit(cfg: HardwareConfig) -> int:
    """``hardware.safety.max_stale_cycles``, or by default the most whole periods a joint needs,
    at its velocity limit, to cross the soft-limit zone, at least 2::

        max_stale_cycles = max(2, floor(soft_zone / (max_j velocity_limit_j * period)))

    With the defaults (5 deg, 4.5 rad/s, 19.4 ms): 19 at 1 ms, 9 at 2 ms, 4 at 4 ms. The rule: on
    held samples the controller is blind, and blind the joint must not be able to pass from
    outside the soft zone to beyond the hard limit."""
    n = cfg.safety.max_stale_cycles
    if n is not None:
        return int(n)
    s = cfg.safety
    blind = s.soft_zone / max(s.velocity_limit)
    return max(2, int(math.floor(blind / cfg.period + 1e-9)))


@dataclass(frozen=True)
class TripEvent:
    cycle: int
    t: float
    reason: str
    joint: str
    value: float
    limit: float
    state: str


# -- the kernels' layouts, each declared once next to the function that packs it -----------------
# Per-joint limits, one row each: an array (len(JOINT_LIMITS), N_JOINTS), immutable.
JOINT_LIMITS = ("q_min", "q_max", "v_max", "e_max", "tau_max", "damping")
JL_Q_MIN, JL_Q_MAX, JL_V_MAX, JL_E_MAX, JL_TAU_MAX, JL_DAMPING = range(len(JOINT_LIMITS))
# Scalar limits: an array (len(LIMITS),), immutable.
LIMITS = ("gap_max", "max_overruns", "jump", "stuck_speed", "stuck_cycles", "max_stale",
          "zone", "k_wall", "b_wall", "safe_tau")
(L_GAP_MAX, L_MAX_OVERRUNS, L_JUMP, L_STUCK_SPEED, L_STUCK_CYCLES, L_MAX_STALE,
 L_ZONE, L_K_WALL, L_B_WALL, L_SAFE_TAU) = range(len(LIMITS))


def pack_limits(cfg: HardwareConfig) -> tuple[np.ndarray, np.ndarray]:
    """The supervisor's model: (joint limits in the JOINT_LIMITS layout, scalars in LIMITS)."""
    s = cfg.safety
    joint = np.empty((len(JOINT_LIMITS), N_JOINTS))
    joint[JL_Q_MIN] = s.q_min
    joint[JL_Q_MAX] = s.q_max
    joint[JL_V_MAX] = s.velocity_limit
    joint[JL_E_MAX] = s.tracking_error_limit
    joint[JL_TAU_MAX] = s.torque_limit
    joint[JL_DAMPING] = s.safe_damping
    lim = np.empty(len(LIMITS))
    lim[L_GAP_MAX] = s.watchdog_periods * cfg.period
    lim[L_MAX_OVERRUNS] = cfg.max_consecutive_overruns
    lim[L_JUMP] = s.jump_limit
    lim[L_STUCK_SPEED] = s.stuck_speed
    lim[L_STUCK_CYCLES] = s.stuck_cycles
    lim[L_MAX_STALE] = stale_limit(cfg)
    lim[L_ZONE] = s.soft_zone
    lim[L_K_WALL] = s.soft_stiffness
    lim[L_B_WALL] = s.soft_damping
    lim[L_SAFE_TAU] = s.safe_torque
    joint.setflags(write=False)
    lim.setflags(write=False)
    return joint, lim


# The cycle's mode flags (integers): an int64 array (len(FLAGS),), written every cycle.
FLAGS = ("estop", "overrun_trip", "armed", "check_tracking")
F_ESTOP, F_OVERRUN_TRIP, F_ARMED, F_CHECK_TRACKING = range(len(FLAGS))


def pack_flags(out: np.ndarray, estop: bool, overrun_trip: bool, armed: bool, check_tracking: bool) -> None:
    out[F_ESTOP] = estop
    out[F_OVERRUN_TRIP] = overrun_trip
    out[F_ARMED] = armed
    out[F_CHECK_TRACKING] = check_tracking


# Per-joint counters, the supervisor's mutable data: an int64 array (len(COUNTERS), N_JOINTS);
# with it ``q_fresh`` (the last fresh sample per joint, NaN before the first).
COUNTERS = ("stale", "stuck")
C_STALE, C_STUCK = range(len(COUNTERS))
# The first trip of a cycle: ``who`` int64 (reason, joint), ``what`` float64 (value, limit).
WHO_REASON, WHO_JOINT = 0, 1
WHAT_VALUE, WHAT_LIMIT = 0, 1


def new_data() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(counters, q_fresh, who, what), cleared."""
    return (np.zeros((len(COUNTERS), N_JOINTS), dtype=np.int64), np.full(N_JOINTS, np.nan),
            np.zeros(2, dtype=np.int64), np.zeros(2))


# -- the kernels ---------------------------------------------------------------------------------
@njit(cache=True)
def _fire(fired, who, what, reason, joint, value, limit):
    """Mark ``reason`` fired; the first one of the cycle names the trip."""
    if who[WHO_REASON] == Trip.NONE:
        who[WHO_REASON] = reason
        who[WHO_JOINT] = joint
        what[WHAT_VALUE] = value
        what[WHAT_LIMIT] = limit
    return fired | (1 << reason)


@njit(cache=True)
def _first(mask, value):
    for j in range(mask.shape[0]):
        if mask[j] == value:
            return j
    return -1


@njit(cache=True)
def check_kernel(q, dq, fresh, periods, fault, alive, enabled, error_code, ref_q, ref_dq, tau_cmd,
                 gap, consecutive_overruns, flags, joint_limits, limits, counters, q_fresh, who, what):
    """All checks of one cycle, in the module docstring's order. Returns ``(fired, finite)``;
    the first trip goes into ``who``/``what``; ``counters`` and ``q_fresh`` are updated."""
    q_min, q_max = joint_limits[JL_Q_MIN], joint_limits[JL_Q_MAX]
    v_max, e_max = joint_limits[JL_V_MAX], joint_limits[JL_E_MAX]
    gap_max, max_overruns = limits[L_GAP_MAX], limits[L_MAX_OVERRUNS]
    jump, max_stale = limits[L_JUMP], limits[L_MAX_STALE]
    stuck_speed, stuck_cycles = limits[L_STUCK_SPEED], limits[L_STUCK_CYCLES]
    estop, overrun_trip = flags[F_ESTOP] != 0, flags[F_OVERRUN_TRIP] != 0
    armed, check_tracking = flags[F_ARMED] != 0, flags[F_CHECK_TRACKING] != 0
    stale, stuck = counters[C_STALE], counters[C_STUCK]
    n = q.shape[0]
    fired = 0
    who[WHO_REASON] = Trip.NONE
    who[WHO_JOINT] = -1

    if estop:
        fired = _fire(fired, who, what, Trip.ESTOP, -1, 1.0, 0.0)
    if gap > gap_max:
        fired = _fire(fired, who, what, Trip.LOOP_WATCHDOG, -1, gap, gap_max)
    if overrun_trip:
        fired = _fire(fired, who, what, Trip.OVERRUN, -1, float(consecutive_overruns), max_overruns)
    # drives
    j = _first(fault, True)
    if j < 0 and armed:
        j = _first(enabled, False)
    if j >= 0:
        fired = _fire(fired, who, what, Trip.DRIVE_FAULT, j, float(error_code[j]), 0.0)
    j = _first(alive, False)
    if j >= 0:
        fired = _fire(fired, who, what, Trip.DRIVE_LOST, j, 0.0, 0.0)
    # freshness: stale[j] = held samples in a row (a fresh one resets it after the jump check)
    js = -1
    for j in range(n):
        if not fresh[j]:
            stale[j] += 1
            if js < 0 and stale[j] > max_stale:
                js = j
    if js >= 0:
        fired = _fire(fired, who, what, Trip.STALE_FEEDBACK, js, float(stale[js]), max_stale)
    # sensor sanity
    jn = -1
    for j in range(n):
        if not (np.isfinite(q[j]) and np.isfinite(dq[j])):
            jn = j
            break
    finite = jn < 0
    if not finite:
        v = q[jn] if not np.isfinite(q[jn]) else dq[jn]
        fired = _fire(fired, who, what, Trip.SENSOR_NAN, jn, v, 0.0)
    else:
        jj, jst, d_jump, allowed_jump = -1, -1, 0.0, 0.0
        for j in range(n):
            if fresh[j]:  # against the last fresh sample: stale[j] + 1 cycles or the bus's periods ago
                d = abs(q[j] - q_fresh[j])
                allowed = jump * max(stale[j] + 1, periods[j])
                if jj < 0 and d > allowed:  # NaN before the first sample compares False
                    jj, d_jump, allowed_jump = j, d, allowed
                if d == 0.0 and abs(ref_dq[j]) > stuck_speed:
                    stuck[j] += 1
                else:
                    stuck[j] = 0
                q_fresh[j] = q[j]
            if jst < 0 and stuck[j] >= stuck_cycles:
                jst = j
        if jj >= 0:
            fired = _fire(fired, who, what, Trip.ENCODER_JUMP, jj, d_jump, allowed_jump)
        if jst >= 0:
            fired = _fire(fired, who, what, Trip.ENCODER_STUCK, jst, q[jst], stuck_cycles)
        for j in range(n):
            if q[j] < q_min[j]:
                fired = _fire(fired, who, what, Trip.POSITION_LIMIT, j, q[j], q_min[j])
                break
        for j in range(n):
            if q[j] > q_max[j]:
                fired = _fire(fired, who, what, Trip.POSITION_LIMIT, j, q[j], q_max[j])
                break
        for j in range(n):
            if abs(dq[j]) > v_max[j]:
                fired = _fire(fired, who, what, Trip.VELOCITY_LIMIT, j, dq[j], v_max[j])
                break
        if check_tracking:
            for j in range(n):
                if abs(q[j] - ref_q[j]) > e_max[j]:
                    fired = _fire(fired, who, what, Trip.TRACKING_ERROR, j, q[j] - ref_q[j], e_max[j])
                    break
    for j in range(n):
        if fresh[j]:
            stale[j] = 0
    for j in range(n):
        if not np.isfinite(tau_cmd[j]):
            fired = _fire(fired, who, what, Trip.COMMAND_NAN, j, tau_cmd[j], 0.0)
            break
    return fired, finite


@njit(cache=True)
def output_kernel(state, q, dq, tau_cmd, finite, joint_limits, limits, tau):
    """The torque of ``state`` (a ``SafetyState`` as an integer; module docstring) into ``tau``.
    Returns ``(sat_mask, soft_mask)``."""
    q_min, q_max = joint_limits[JL_Q_MIN], joint_limits[JL_Q_MAX]
    tau_max, D = joint_limits[JL_TAU_MAX], joint_limits[JL_DAMPING]
    zone, k_wall, b_wall = limits[L_ZONE], limits[L_K_WALL], limits[L_B_WALL]
    safe_tau = limits[L_SAFE_TAU]
    n = q.shape[0]
    sat = 0
    soft = 0
    if state == SafetyState.OK:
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
    elif state == SafetyState.DAMPING and finite:
        for j in range(n):
            tau[j] = min(safe_tau, max(-safe_tau, -D[j] * dq[j]))
    else:
        for j in range(n):
            tau[j] = 0.0
    for j in range(n):  # belt and braces: never send a non-finite torque
        if not np.isfinite(tau[j]):
            for i in range(n):
                tau[i] = 0.0
            break
    return sat, soft


class Supervisor:
    """See the module docstring. ``step`` returns the torque to send (an owned array)."""

    def __init__(self, cfg: HardwareConfig):
        self.period = cfg.period
        self.max_overruns = cfg.max_consecutive_overruns
        self.max_stale_cycles = stale_limit(cfg)
        self.damp_time = cfg.safety.safe_damp_time
        self.joint_limits, self.limits = pack_limits(cfg)  # the model (immutable)
        self.flags = np.zeros(len(FLAGS), dtype=np.int64)  # the data (mutable)
        self.counters, self.q_fresh, self.who, self.what = new_data()
        self._tau = np.zeros(N_JOINTS)
        self.events: list[TripEvent] = []
        self.estop_request = False  # set from a signal handler or a key reader thread
        self.armed = False  # drives expected in Operation enabled
        self.reset()
        # compile (or load from the cache) now, not in the loop's first cycle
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
        self.counters[:] = 0
        self.q_fresh[:] = np.nan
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
    def step(self, cycle: int, t: float, start: float, overrun: bool, meas: JointState,
             ref: Reference, tau_cmd: np.ndarray) -> np.ndarray:
        """Check everything, update the state, return the torque to send this cycle.

        ``start`` is the cycle's start on the loop's monotonic clock [s]; ``overrun`` tells
        whether the previous cycle overran; ``meas.fresh`` whether each sample is new.
        """
        gap = 0.0 if self._last_start is None else start - self._last_start
        self._last_start = start
        self._consecutive_overruns = self._consecutive_overruns + 1 if overrun else 0
        pack_flags(self.flags, estop=self.estop_request or meas.estop,
                   overrun_trip=self._consecutive_overruns > self.max_overruns or self._overrun_trip,
                   armed=self.armed, check_tracking=self.state == SafetyState.OK and self.check_tracking)
        self.fired, finite = self._checks(gap, meas, ref, tau_cmd)
        if self.fired:
            who, what = self.who, self.what
            self._transition(cycle, t, (Trip(int(who[WHO_REASON])), int(who[WHO_JOINT]),
                                        float(what[WHAT_VALUE]), float(what[WHAT_LIMIT])))
        elif self.state == SafetyState.DAMPING:
            self._transition(cycle, t, None)
        self.sat_mask, self.soft_mask = self._output(meas.q, meas.dq, tau_cmd, finite)
        return self._tau

    def _checks(self, gap: float, meas: JointState, ref: Reference, tau_cmd: np.ndarray) -> tuple[int, bool]:
        return check_kernel(meas.q, meas.dq, meas.fresh, meas.periods, meas.fault, meas.alive, meas.enabled,
                            meas.error_code, ref.q, ref.dq, tau_cmd, gap, self._consecutive_overruns,
                            self.flags, self.joint_limits, self.limits, self.counters, self.q_fresh,
                            self.who, self.what)

    def _output(self, q: np.ndarray, dq: np.ndarray, tau_cmd: np.ndarray, finite: bool) -> tuple[int, int]:
        return output_kernel(int(self.state), q, dq, tau_cmd, finite, self.joint_limits, self.limits,
                             self._tau)

    def _transition(self, cycle: int, t: float, first: tuple | None) -> None:
        if first is not None:
            to_off = any((self.fired >> int(r)) & 1 for r in UNTRUSTED)
            if self.state == SafetyState.OK:
                self.trip, self.trip_joint, self.trip_value, self.trip_limit = first
                self.trip_t = t
                self._enter(SafetyState.OFF if to_off else SafetyState.DAMPING, cycle, t, first)
            elif self.state == SafetyState.DAMPING and to_off:
                reason = next(r for r in sorted(UNTRUSTED) if (self.fired >> int(r)) & 1)
                self._enter(SafetyState.OFF, cycle, t, (reason, -1, float("nan"), 0.0))
        if self.state == SafetyState.DAMPING and t - self.trip_t >= self.damp_time:
            self._enter(SafetyState.OFF, cycle, t, ("damp_time_elapsed", -1, t - self.trip_t, self.damp_time))

    def _enter(self, state: SafetyState, cycle: int, t: float, why: tuple) -> None:
        reason, joint, value, limit = why
        self.state = state
        if state == SafetyState.OFF:
            self.wants_quick_stop = True
        name = reason if isinstance(reason, str) else reason.name.lower()
        self.events.append(TripEvent(cycle, t, name, JOINTS[joint] if joint >= 0 else "",
                                     float(value), float(limit), state.name.lower()))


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
