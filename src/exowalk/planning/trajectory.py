"""The desired joint motion: an immutable, periodic ``JointTrajectory`` and its ``Reference``.

The planner samples the gait on a uniform grid of period ``dt``: the initial step from
standing, then (from ``periodic_start`` on) the whole step cycle of period ``T`` repeated.
Beyond the sampled span the trajectory repeats its last whole cycle, so a controller can ask
for ``q_d(t)`` at any ``t >= 0`` (Assumption 1: ``q_d(t) = q_d(t - T)`` in the periodic part).

Off-grid times are interpolated consistently: cubic Hermite on ``q`` (with ``dq``), cubic
Hermite on ``dq`` (with ``ddq``), linear on ``ddq``. On the grid the samples are returned
exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS


@dataclass(eq=False)
class Reference:
    """Mutable holder of the desired state at one time, filled in place each tick."""

    q: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    dq: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    ddq: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    t: float = 0.0


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Desired angles, velocities and accelerations of the joints on a uniform grid.

    Attributes
    ----------
    dt : grid period [s]; sample ``k`` is at ``t = k dt``.
    q, dq, ddq : arrays (N, n) in rad, rad/s, rad/s^2, columns in ``joints`` order.
    period : T, the period of the repeated cycle [s] (already stretched).
    periodic_start : time [s] from which ``q_d(t + T) = q_d(t)``.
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
