"""The desired joint motion: an immutable, periodic ``JointTrajectory`` and its ``Reference``.

The types every layer shares (the planner makes a ``JointTrajectory``; controllers, the sim
loop and the real-time loop read it through a ``Reference``). This module imports only NumPy,
:mod:`exowalk.joints` and :mod:`exowalk.errors`: control, sim and hardware read these types
without importing the planner.

The planner samples the gait on a uniform grid of period ``dt``: the initial step from
standing, then (from ``periodic_start`` on) the whole step cycle of period ``T`` repeated.
Beyond the sampled span the trajectory repeats its last whole cycle, so a controller can ask
for ``q_d(t)`` at any ``t >= 0`` (Assumption 1: ``q_d(t) = q_d(t - T)`` in the periodic part).

Off-grid times are interpolated consistently: cubic Hermite on ``q`` (with ``dq``), cubic
Hermite on ``dq`` (with ``ddq``), linear on ``ddq``. On the grid the samples are returned
exactly.

The gait phase of time ``t`` is ``((t - periodic_start) mod T) / T`` in ``[0, 1)`` from
``periodic_start`` on and ``-1`` ("no phase") before it (``gait_phase``); ``sample_into``
writes it into ``Reference.phase``. ``retimed(k)`` stretches the periodic part by ``k`` (a
change of walking speed) and ``SpeedSchedule`` switches from one speed to another at the
start of a given cycle, with the phase continuous across the switch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS


@dataclass(eq=False)
class Reference:
    """Mutable holder of the desired state at one time, filled in place each tick.

    Attributes
    ----------
    q, dq, ddq : ndarray, shape (6,)
        q_d [rad], dq_d [rad/s], ddq_d [rad/s^2] in ``exowalk.JOINTS`` order.
    t : float
        The time they belong to [s].
    phase : float
        Gait phase in [0, 1) of the periodic cycle; -1 before ``periodic_start``.
    """

    q: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    dq: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    ddq: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    t: float = 0.0
    phase: float = -1.0  # gait phase in [0, 1) of the periodic cycle; -1: none (before it)


_PHASE_SNAP = 1e-12  # a phase within this of 1 is the next cycle's 0 (rounding of t / T)


def gait_phase(t: float, periodic_start: float, period: float) -> float:
    """``((t - periodic_start) mod T) / T`` for ``t >= periodic_start`` (within 1e-9 s), else -1.

    Computed as ``c - floor(c)`` with ``c = (t - periodic_start) / T``, the same IEEE operations
    as the vectorised ``gait_phase_array``, so the sim table and ``sample_into`` agree bit for bit.
    """
    d = t - periodic_start
    if d < -1e-9:
        return -1.0
    c = d / period
    ph = c - math.floor(c)
    if ph >= 1.0 - _PHASE_SNAP or ph < 0.0:
        ph = 0.0
    return ph


def gait_phase_array(t: np.ndarray, periodic_start: float, period: float) -> np.ndarray:
    """``gait_phase`` of each time in ``t`` (same operations, same results)."""
    d = np.asarray(t, dtype=np.float64) - periodic_start
    c = d / period
    ph = c - np.floor(c)
    ph = np.where((ph >= 1.0 - _PHASE_SNAP) | (ph < 0.0), 0.0, ph)
    return np.where(d < -1e-9, -1.0, ph)


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Desired angles, velocities and accelerations of the joints on a uniform grid.

    Immutable (the arrays are read-only); ``sample_into(t, ref)`` fills a :class:`Reference`
    at any t >= 0 (Assumption 1: q_d(t) = q_d(t - T) in the periodic part).

    Attributes
    ----------
    dt : float
        Grid period [s]; sample ``k`` is at ``t = k dt``.
    q, dq, ddq : ndarray, shape (N, 6)
        Angles [rad], velocities [rad/s], accelerations [rad/s^2], columns in ``joints`` order.
    period : float
        T, the period of the repeated cycle [s] (already stretched).
    periodic_start : float
        Time [s] from which ``q_d(t + T) = q_d(t)``.
    joints : tuple of str
        Column names, ``exowalk.JOINTS`` by default.
    """

    dt: float
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    period: float
    periodic_start: float
    joints: tuple[str, ...] = JOINTS

    def __post_init__(self) -> None:
        for name in ("q", "dq", "ddq"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        n = len(self.joints)
        if self.q.ndim != 2 or self.q.shape[1] != n:
            raise ExowalkError("trajectory.q", f"must have shape (N, {n}), got {self.q.shape}")
        if self.dq.shape != self.q.shape or self.ddq.shape != self.q.shape:
            raise ExowalkError("trajectory", "q, dq and ddq must have the same shape")
        if not (self.dt > 0 and self.period > 0 and self.periodic_start >= 0):
            raise ExowalkError("trajectory", "dt and period must be > 0, periodic_start >= 0")
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.dq))
                and np.all(np.isfinite(self.ddq))):
            raise ExowalkError("trajectory", "contains NaN or inf")
        if self.periodic_start + self.period > self.duration + 0.5 * self.dt:
            raise ExowalkError(
                "trajectory", "the samples must cover at least one whole period after periodic_start"
            )

    # -- grid -------------------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        return self.q.shape[0]

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return (self.q.shape[0] - 1) * self.dt

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.q.shape[0]) * self.dt

    @property
    def ticks_per_period(self) -> float:
        """T / dt: a whole number when the period is a whole number of grid ticks."""
        return self.period / self.dt

    def wrap(self, t: float) -> float:
        """Map ``t`` into the sampled span using periodicity beyond its end."""
        if t < 0.0:
            raise ExowalkError("t", f"must be >= 0, got {t}")
        if t <= self.duration:
            return t
        # Repeat the last whole cycle: [end - T, end].
        start = self.duration - self.period
        return start + ((t - start) % self.period)

    # -- queries ----------------------------------------------------------------------------
    def sample_into(self, t: float, out: Reference) -> Reference:
        """Fill ``out`` with ``q_d, dq_d, ddq_d`` at time ``t`` (no allocation on the grid)."""
        tw = self.wrap(float(t))
        x = tw / self.dt
        i = int(x)
        s = x - i
        last = self.q.shape[0] - 1
        if i >= last:
            i, s = last, 0.0
        out.t = float(t)
        out.phase = gait_phase(float(t), self.periodic_start, self.period)
        if s < 1e-9 or s > 1.0 - 1e-9:
            k = i + 1 if s > 0.5 else i
            out.q[:] = self.q[k]
            out.dq[:] = self.dq[k]
            out.ddq[:] = self.ddq[k]
            return out
        h = self.dt
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        q0, q1, v0, v1 = self.q[i], self.q[i + 1], self.dq[i], self.dq[i + 1]
        a0, a1 = self.ddq[i], self.ddq[i + 1]
        out.q[:] = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        out.dq[:] = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1
        out.ddq[:] = (1.0 - s) * a0 + s * a1
        return out

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, dq_d, ddq_d)`` at time ``t`` as new arrays."""
        r = self.sample_into(t, Reference())
        return r.q, r.dq, r.ddq

    def column(self, joint: str) -> int:
        return self.joints.index(joint)

    def phase(self, t: float) -> float:
        """The gait phase at ``t`` (``gait_phase``), what ``sample_into`` writes."""
        return gait_phase(float(t), self.periodic_start, self.period)

    def retimed(self, k: float, cycles: int = 2) -> "JointTrajectory":
        """The same gait walked ``k`` times slower (k > 1) or faster (k < 1).

        The initial step (``t < periodic_start``) is kept; the periodic part is stretched in
        time by ``k`` about ``periodic_start``: ``q'(t) = q(t0 + (t - t0) / k)``, angles
        unchanged, ``dq / k``, ``ddq / k^2``, period ``k T``, so the gait phase of ``t`` in the
        new trajectory is the phase of ``t0 + (t - t0) / k`` in this one. ``cycles`` whole
        periods are sampled on the same grid (off-grid source times by ``sample_into``'s
        Hermite interpolation). Unlike the planner's ``stretch`` (which stretches the whole
        plan, initial step included) this changes the walking speed of the repeated cycle only.
        """
        k = float(k)
        if not (k > 0 and math.isfinite(k)):
            raise ExowalkError("retimed.k", f"must be a positive finite factor, got {k}")
        if int(cycles) < 1:
            raise ExowalkError("retimed.cycles", f"must be >= 1, got {cycles}")
        t0 = self.periodic_start
        n0 = int(round(t0 / self.dt))
        n1 = int(math.ceil(int(cycles) * k * self.period / self.dt - 1e-9)) + 1
        ts = t0 + np.arange(n1) * self.dt / k  # source times of the new periodic samples
        q, dq, ddq = np.empty((n1, len(self.joints))), np.empty((n1, len(self.joints))), \
            np.empty((n1, len(self.joints)))
        r = Reference()
        for m in range(n1):
            self.sample_into(float(ts[m]), r)
            q[m], dq[m], ddq[m] = r.q, r.dq / k, r.ddq / (k * k)
        return JointTrajectory(
            self.dt,
            np.vstack([self.q[:n0], q]), np.vstack([self.dq[:n0], dq]), np.vstack([self.ddq[:n0], ddq]),
            k * self.period, n0 * self.dt, self.joints,
        )


class SpeedSchedule:
    """A reference that walks ``trajectory`` until the start of cycle ``switch_cycle``, then
    the same gait ``k`` times slower (``JointTrajectory.retimed``), phase continuous.

    ``t_switch = periodic_start + switch_cycle T``; after it the reference is the retimed
    trajectory at ``t' = periodic_start + (t - t_switch)`` (the retimed cycle starts at phase
    0 exactly where the old one ends). ``period`` / ``periodic_start`` are those of the first
    speed (what a time-indexed memory is built with); ``period_at(t)`` gives the current one.
    Provides ``sample_into`` like a ``JointTrajectory`` (the sim loop tabulates it through it).
    """

    def __init__(self, trajectory: JointTrajectory, k: float, switch_cycle: int):
        if int(switch_cycle) < 0:
            raise ExowalkError("switch_cycle", f"must be >= 0, got {switch_cycle}")
        self.base = trajectory
        self.after = trajectory.retimed(k)
        self.k = float(k)
        self.switch_cycle = int(switch_cycle)
        self.t_switch = trajectory.periodic_start + self.switch_cycle * trajectory.period
        self.dt = trajectory.dt
        self.period = trajectory.period
        self.periodic_start = trajectory.periodic_start
        self.joints = trajectory.joints

    def period_at(self, t: float) -> float:
        return self.period if t < self.t_switch else self.after.period

    def sample_into(self, t: float, out: Reference) -> Reference:
        t = float(t)
        if t < self.t_switch:
            return self.base.sample_into(t, out)
        self.after.sample_into(self.periodic_start + (t - self.t_switch), out)
        out.t = t
        return out

    def phase(self, t: float) -> float:
        t = float(t)
        if t < self.t_switch:
            return self.base.phase(t)
        return self.after.phase(self.periodic_start + (t - self.t_switch))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = self.sample_into(t, Reference())
        return r.q, r.dq, r.ddq
