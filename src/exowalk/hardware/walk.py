"""The walk of a session: the plan, walked faster or slower and with longer or shorter steps.

The reference is the plan's joint path at *plan time* ``tau`` (the base plan's gait time),
and ``tau`` advances at the *rate* ``r`` (the walking speed, a share of the plan's):
``dtau/dt = r``. While nothing was changed, ``r = 1`` and ``tau`` is the time since the walk
began: the plan's reference, bit for bit. A change (``faster``, ``slower``, ``longer``,
``shorter``) is scheduled at the next *step boundary* ``tau_b`` of the repeated cycle (the
switch times of the plan's stopping steps, :class:`~exowalk.planning.stopping.StopTable`:
the double support that ends a step; without a table, phases 0 and 1/2) and walked over the
next step, ``D = T/2`` of plan time, with the minimum-jerk quintic ``s(u)``,
``u = (tau - tau_b) / D``:

- the rate: ``r(tau) = r_0 + (r_1 - r_0) s(u)`` (rule 5 of docs/tuning.md: the same path at
  another speed, which the ARC's speed tables expect);
- the path: ``Q(tau) = (1 - w) Q_a(tau) + w Q_b(tau)``, ``w = s(u)``, from the step length
  ``a`` to ``b`` (:mod:`~exowalk.planning.variants`: each path read at the plan's gait phase).

So the reference is continuous in angle, speed and acceleration across a change:
``q = Q(tau)``, ``dq = Q'(tau) r``, ``ddq = Q''(tau) r^2 + Q'(tau) r'(tau) r``, with
``Q' = (1 - w) Q_a' + w Q_b' + w' (Q_b - Q_a)`` and
``Q'' = (1 - w) Q_a'' + w Q_b'' + 2 w' (Q_b' - Q_a') + w'' (Q_b - Q_a)`` (primes: d/dtau; the
path's own ``dq``, ``ddq`` are its d/dtau at the plan's speed). ``tau`` is integrated by the
midpoint rule during a change and is affine in ``t`` between changes. The controller's time
and the gait phase are those of ``tau``: a phase- or time-indexed memory stays on the path.

A change is accepted only if it stays within ``[hardware.adjust]`` and within the drives:
for every joint, ``r x`` the path's (or the blend's) peak ``|dq|`` at most the drive's
speed limit and 90 % of ``hardware.safety.velocity_limit`` (:func:`~exowalk.planning.variants.speed_peaks`);
one change at a time (a second while one is pending or being walked is refused).
"""

from __future__ import annotations

import math

import numpy as np

from exowalk.planning.variants import StepVariant, blend_peak
from exowalk.reference import JointTrajectory, Reference, gait_phase


def smoothstep(u: float) -> tuple[float, float, float]:
    """Quintic s(u) = 10u^3 - 15u^4 + 6u^5 and its first two derivatives, u clipped to [0, 1]."""
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


class WalkSchedule:
    """The walking reference of a session with its pending change (module doc).

    ``variants``: the step lengths (:func:`~exowalk.planning.variants.plan_step_variants`,
    the plan's own among them with index 0); ``boundaries``: the step-boundary phases of the
    repeated cycle; ``limit``: per joint, the largest reference speed the drives allow [rad/s];
    ``speed_step``, ``speed_min``, ``speed_max``: ``hardware.adjust``'s."""

    def __init__(self, trajectory: JointTrajectory, variants: list[StepVariant] | None, boundaries, limit,
                 speed_step: float, speed_min: float, speed_max: float):
        self.base = trajectory
        self.T = trajectory.period
        self.ps = trajectory.periodic_start
        self.D = 0.5 * self.T
        self.variants = {v.index: v for v in (variants or [])}
        if 0 not in self.variants:
            from exowalk.planning.variants import path_peak

            self.variants[0] = StepVariant(0, 1.0, trajectory, "", path_peak(trajectory))
        self.boundaries = sorted(float(b) % 1.0 for b in boundaries)
        self.limit = np.asarray(limit, dtype=np.float64)
        self.speed_step, self.speed_min, self.speed_max = float(speed_step), float(speed_min), float(speed_max)
        self._blend_peaks: dict = {}
        self._ra, self._rb = Reference(), Reference()
        self.reset()

    # -- state ------------------------------------------------------------------------------
    def reset(self) -> None:
        """The plan from its start: ``tau = 0``, the plan's speed and step."""
        self.tau = 0.0
        self.t_anchor = self.tau_anchor = 0.0
        self.t_last = 0.0
        self.rate = 1.0  # r_0
        self.step = 0  # the variant walked (a)
        self.pending = None  # (tau_b, step b, rate r_1, command)
        self.blending = False
        self.started: str = ""  # the command whose change began at the last sample (for the logbook)

    @property
    def on_plan(self) -> bool:
        """The plan itself (its speed, its step, no change pending): its stopping steps apply."""
        return self.step == 0 and self.rate == 1.0 and self.pending is None and not self.blending

    @property
    def speed(self) -> float:
        return self.rate

    @property
    def step_share(self) -> float:
        return self.variants[self.step].share

    def next_boundary(self, tau: float) -> float:
        """The first step boundary after ``tau`` (strictly) in the repeated cycle."""
        start = max(tau, self.ps)
        c = (start - self.ps) / self.T
        n = math.floor(c)
        for m in (n, n + 1):
            for b in self.boundaries:
                tb = self.ps + (m + b) * self.T
                if tb > tau + 1e-9 and tb >= self.ps:
                    return tb
        return self.ps + (n + 2) * self.T  # unreachable with a boundary in [0, 1)

    # -- commands ---------------------------------------------------------------------------
    def request(self, command: str) -> tuple[bool, str, float]:
        """Schedule ``faster``/``slower``/``longer``/``shorter`` at the next step boundary:
        ``(accepted, reason, tau_b)``."""
        if self.pending is not None or self.blending:
            return False, "a change is already under way (one per step)", math.nan
        r, j = self.rate, self.step
        if command in ("faster", "slower"):
            f = 1.0 + self.speed_step
            r1 = r * f if command == "faster" else r / f
            if abs(r1 - 1.0) < 1e-9:
                r1 = 1.0
            if r1 > self.speed_max * (1 + 1e-9):
                return False, (f"{r:.2f} x the plan's speed is the fastest "
                               f"(hardware.adjust.speed_max {self.speed_max:g})"), math.nan
            if r1 < self.speed_min * (1 - 1e-9):
                return False, (f"{r:.2f} x the plan's speed is the slowest "
                               f"(hardware.adjust.speed_min {self.speed_min:g})"), math.nan
            j1 = j
        else:
            j1 = j + (1 if command == "longer" else -1)
            r1 = r
            v = self.variants.get(j1)
            if v is None:
                edge = "longest" if command == "longer" else "shortest"
                return False, (f"{self.step_share:.2f} x the plan's step is the {edge} "
                               "(hardware.adjust.step_min/step_max)"), math.nan
            if v.trajectory is None:
                return False, f"a step of {v.share:.2f} x the plan's cannot be planned: {v.reason}", math.nan
        tau_b = self.next_boundary(self.tau + 1e-6)
        over = self._over_drives(j, j1, r, r1, tau_b)
        if over:
            return False, over, math.nan
        self.pending = (tau_b, j1, r1, command)
        share = self.variants[j1].share
        return True, f"at plan time {tau_b:.3f} s: speed {r1:.2f}, step {share:.2f} x the plan's", tau_b

    def cancel(self) -> str:
        """Drop a pending change (a stop came first); its command, or ''."""
        if self.pending is None:
            return ""
        cmd = self.pending[3]
        self.pending = None
        return cmd

    def _over_drives(self, j0: int, j1: int, r0: float, r1: float, tau_b: float) -> str:
        if j0 == j1:
            peak = self.variants[j1].peak
        else:
            ph = gait_phase(tau_b, self.ps, self.T)
            key = (j0, j1, round(ph, 6))
            if key not in self._blend_peaks:
                self._blend_peaks[key] = blend_peak(self.variants[j0].trajectory, self.variants[j1].trajectory, ph)
            peak = np.maximum(self._blend_peaks[key], self.variants[j1].peak)
        v = max(r0, r1) * peak
        i = int(np.argmax(v / self.limit))
        if v[i] > self.limit[i] * (1.0 + 1e-6):
            from exowalk.joints import JOINTS

            return (f"{JOINTS[i]} would reach {v[i]:.2f} rad/s, above the {self.limit[i]:.2f} rad/s the drives allow "
                    f"(speed {max(r0, r1):.2f} x the plan's)")
        return ""

    # -- the reference ------------------------------------------------------------------------
    def sample_into(self, t_walk: float, ref: Reference) -> float:
        """Fill ``ref`` at ``t_walk`` seconds of walk (non-decreasing between resets); returns ``tau``."""
        self.started = ""
        if not self.blending:
            tau = self.tau_anchor + self.rate * (t_walk - self.t_anchor)
            p = self.pending
            if p is not None and tau >= p[0]:
                # the change begins at the boundary: re-anchor there, then integrate
                t_b = self.t_anchor + (p[0] - self.tau_anchor) / self.rate
                self.blending = True
                self.started = p[3]
                self._from, self._to = self.step, p[1]
                self._r0, self._r1 = self.rate, p[2]
                self._tau_b = p[0]
                self.pending = None
                self.tau, self.t_last = p[0], t_b
            else:
                self.tau, self.t_last = tau, t_walk
                self._walked(self.step, self.rate, tau, ref)
                ref.t = tau
                ref.phase = gait_phase(tau, self.ps, self.T)
                return tau
        # a change being walked: midpoint rule on dtau/dt = r(tau)
        h = t_walk - self.t_last
        if h > 0.0:
            r_a = self._rate_at(self.tau)
            self.tau += h * self._rate_at(self.tau + 0.5 * h * r_a)
            self.t_last = t_walk
        u = (self.tau - self._tau_b) / self.D
        if u >= 1.0:  # the change is walked: the new path and speed, affine again
            self.blending = False
            self.step, self.rate = self._to, self._r1
            self.t_anchor, self.tau_anchor = t_walk, self.tau
            return self.sample_into(t_walk, ref)
        s, ds, dds = smoothstep(u)
        r = self._r0 + (self._r1 - self._r0) * s
        dr = (self._r1 - self._r0) * ds / self.D  # dr/dtau
        a, b = self._ra, self._rb
        self._path(self._from, self.tau, a)
        self._path(self._to, self.tau, b)
        w, dw, ddw = s, ds / self.D, dds / (self.D * self.D)
        # Q, Q', Q'' of the blend (module doc), into a
        dq_ab = b.dq - a.dq
        q_ab = b.q - a.q
        ref.q[:] = a.q + w * q_ab
        qp = a.dq + w * dq_ab + dw * q_ab
        qpp = a.ddq + w * (b.ddq - a.ddq) + 2.0 * dw * dq_ab + ddw * q_ab
        ref.dq[:] = qp * r
        ref.ddq[:] = qpp * (r * r) + qp * (dr * r)
        ref.t = self.tau
        ref.phase = gait_phase(self.tau, self.ps, self.T)
        return self.tau

    def _rate_at(self, tau: float) -> float:
        u = (tau - self._tau_b) / self.D
        return self._r0 + (self._r1 - self._r0) * smoothstep(u)[0]

    def _path(self, j: int, tau: float, out: Reference) -> Reference:
        """Path ``j`` at plan time ``tau`` (read at the plan's gait phase), its d/dtau's."""
        if j == 0:
            return self.base.sample_into(tau, out)
        tr = self.variants[j].trajectory
        ph = gait_phase(tau, self.ps, self.T)
        if ph < 0.0:
            return self.base.sample_into(tau, out)
        return tr.sample_into(tr.periodic_start + ph * tr.period, out)

    def state_at(self, tau: float, out: Reference) -> Reference:
        """The reference at a future boundary ``tau`` once any change under way has been walked
        (path and speed of the last change), for planning a stop there."""
        j, r = (self._to, self._r1) if self.blending else (self.step, self.rate)
        return self._walked(j, r, tau, out)

    def _walked(self, j: int, r: float, tau: float, out: Reference) -> Reference:
        """Path ``j`` at plan time ``tau`` walked at the steady rate ``r``: ``dq = Q' r``,
        ``ddq = Q'' r^2`` (the plan itself, bit for bit, at ``j = 0``, ``r = 1``)."""
        self._path(j, tau, out)
        if r != 1.0:
            out.dq *= r
            out.ddq *= r * r
        return out
