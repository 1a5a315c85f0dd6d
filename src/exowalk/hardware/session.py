"""A walking session on the runtime: controlled start, walk, stop into standing, hold, fade.

The reference the loop follows, phase by phase (the log's ``phase`` column):

``ramp`` (controlled start)
    The measured pose must be inside the joint limits ``[q_min, q_max]`` (else
    :meth:`Session.check_start` refuses it: :class:`~exowalk.errors.ExowalkError` naming the
    joint, exit 2, before any drive is enabled). From it the reference moves to the plan's first
    pose along the minimum-jerk quintic ``s(u) = 10u^3 - 15u^4 + 6u^5`` (zero velocity and
    acceleration at both ends) over ``T = max(start_ramp, 1.875 max_j |delta_j| / (start_speed
    v_lim,j))``: its peak speed ``1.875 |delta_j| / T`` is at most ``start_speed`` (half) of each
    joint's velocity limit. The gait clock is held at 0.
``gait``
    The planned walk, gait time ``t - T`` (the weight shift first).
``stopping``
    A normal stop -- SIGINT once, SIGTERM, the ``q`` key, the end of ``--duration`` -- lets the
    current step finish and then walks the stopping step of
    :mod:`~exowalk.planning.stopping` (DCM to the middle of the feet, the weight shift run
    backwards), planned before the loop started (:class:`~exowalk.planning.stopping.StopTable`).
    Without a DCM plan (a synthetic reference), or where a planned stop does not match the
    walk, the reference goes from where it is to the plan's first pose along the quintic with
    the reference's own velocity and acceleration at the start (``JointStop``), at ``start_speed``.
    A stop requested during the ramp lets the ramp end (it ends standing).
``standing``
    The standing pose, held (velocity and acceleration zero) for ``hold_time``.
``fade``
    The controller's torque times ``1 - s(u)`` over ``stop_fade`` (the tracking check off); the
    reference keeps doing what it did. Entered after ``hold_time`` of standing, on a second
    normal stop request in any phase, or by the ``fade`` overrun policy.
``done``
    Zero torque; the loop then disables the drives.

An e-stop (second SIGINT, SIGUSR1, space) bypasses all this: it is the supervisor's.
``stop_report`` (timing.json ``stop``) gives the request, switch, standing and fade times.
"""

from __future__ import annotations

import math

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS, N_JOINTS
from exowalk.planning.stopping import JointStop, StopTable
from exowalk.reference import JointTrajectory, Reference

PHASES = ["ramp", "gait", "stopping", "standing", "fade", "done"]
RAMP, GAIT, STOPPING, STANDING, FADE, DONE = range(6)
RAMP_PEAK = 1.875  # max ds/du of the quintic: the ramp's peak speed is RAMP_PEAK |delta| / T


def smoothstep(u: float) -> tuple[float, float, float]:
    """Quintic s(u) = 10u^3 - 15u^4 + 6u^5 and its first two derivatives, u clipped to [0, 1]."""
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


class Session:
    """The phase machine of one run (module doc). ``reference(t, ref)`` once per cycle."""

    def __init__(self, cfg: HardwareConfig, trajectory: JointTrajectory, stops: StopTable | None = None):
        self.cfg = cfg
        self.traj = trajectory
        self.stops = stops
        self.v_lim = np.array(cfg.safety.velocity_limit, dtype=np.float64)
        self.q_min = np.array(cfg.safety.q_min, dtype=np.float64)
        self.q_max = np.array(cfg.safety.q_max, dtype=np.float64)
        self.gait0 = Reference()
        trajectory.sample_into(0.0, self.gait0)
        self.q_stand = self.gait0.q.copy()
        self.q_hold = self.q_stand.copy()  # the standing pose held (the stop's last pose)
        self.ramp_time = float(cfg.start_ramp)
        self.hold_time = float(cfg.hold_time)
        self.fade_time = float(cfg.stop_fade)
        self.phase = RAMP
        self.motion = RAMP  # what the reference does (the fade keeps it)
        self.t_gait = 0.0
        self.requests = 0
        self.stop_pending = False
        self.q0 = np.zeros(N_JOINTS)
        self.delta = np.zeros(N_JOINTS)
        self._sel = None  # (switch time, StoppingStep or JointStop)
        self._t_switch = math.inf
        self._t_standing = math.inf
        self._fade_start = 0.0
        self.stop_report: dict = {}

    # -- start ------------------------------------------------------------------------------
    def check_start(self, q: np.ndarray) -> None:
        """Refuse a measured pose outside the joint limits (or unreadable), naming the joint."""
        for j, name in enumerate(JOINTS):
            v = float(q[j])
            if not math.isfinite(v):
                raise ExowalkError(f"start pose {name}", "the joint's position cannot be read (not finite)")
            if not self.q_min[j] <= v <= self.q_max[j]:
                raise ExowalkError(
                    f"start pose {name}",
                    f"{math.degrees(v):.2f} deg is outside the joint's limits "
                    f"[{math.degrees(self.q_min[j]):.2f}, {math.degrees(self.q_max[j]):.2f}] deg "
                    "(hardware.safety.q_min/q_max): move it inside before starting",
                )

    def start(self, q: np.ndarray) -> None:
        """Plan the ramp from the measured pose ``q`` (first cycle)."""
        self.q0[:] = q if np.isfinite(q).all() else self.gait0.q
        np.subtract(self.gait0.q, self.q0, out=self.delta)
        if self.ramp_time > 0.0:
            need = float(np.max(RAMP_PEAK * np.abs(self.delta) / (self.cfg.start_speed * self.v_lim)))
            self.ramp_time = max(self.ramp_time, need)
        self.phase = self.motion = RAMP if self.ramp_time > 0.0 else GAIT

    # -- requests -----------------------------------------------------------------------------
    def request_stop(self, t: float, reason: str) -> bool:
        """A normal stop request at loop time ``t``; the second one fades. True if it is new."""
        self.requests += 1
        if self.stops == "fade":  # a harness that wants the run to end at once (fault drills)
            self.stop_report = {"reason": reason, "requested_t": t, "planner": "fade"}
            self.start_fade(t, reason)
            return self.requests == 1
        if self.requests == 1:
            self.stop_pending = True
            self.stop_report = {"reason": reason, "requested_t": t, "requested_t_gait": self.t_gait,
                                "requested_phase": PHASES[self.phase]}
            return True
        self.start_fade(t, reason)
        return False

    def start_fade(self, t: float, reason: str = "") -> None:
        if self.phase in (FADE, DONE):
            return
        self.phase = FADE
        self._fade_start = t
        self.stop_report.setdefault("reason", reason)
        self.stop_report["fade_t"] = t
        self.stop_report["fade_reason"] = reason

    # -- the reference, once per cycle ----------------------------------------------------------
    def reference(self, t: float, ref: Reference) -> float:
        """Fill ``ref`` for loop time ``t``, advance the phase; returns the gait time."""
        m = self.motion
        if m == RAMP:
            if t < self.ramp_time:
                self._ramp(t, ref)
                return 0.0
            m = self.motion = STANDING if self.stop_pending else GAIT
            if m == STANDING:
                self._standing_from(t)
            if self.phase == RAMP:
                self.phase = m
        self.t_gait = t - self.ramp_time
        if m == GAIT:
            if self.t_gait >= self._t_switch:
                m = self.motion = STOPPING
                if self.phase == GAIT:
                    self.phase = STOPPING
                self.stop_report["switch_t"] = t
            else:
                self.traj.sample_into(self.t_gait, ref)
                return self.t_gait
        if m == STOPPING:
            s = self.t_gait - self._t_switch
            self._sel[1].sample_into(s, ref)
            ref.t = self.t_gait
            ref.phase = -1.0
            if s >= self._t_standing:
                self.motion = STANDING
                self._standing_from(t)
            return self.t_gait
        # standing (held)
        ref.q[:] = self.q_hold
        ref.dq[:] = 0.0
        ref.ddq[:] = 0.0
        ref.t = self.t_gait
        ref.phase = -1.0
        if self.phase == STANDING and t - self.stop_report["standing_t"] >= self.hold_time - 1e-12:
            self.start_fade(t, "hold_time")
        return self.t_gait

    def gait_weight(self) -> float:
        """How much of the gait's periodic disturbance D(t) the plant meets now (the ``sim``
        backend's, docs/interpretation.md): 0 before the gait and standing, 1 walking; it fades
        in over the start (quintic s of the gait time over the initial step, until the repeated
        cycle at ``periodic_start``) and out over the stopping step, its mirror (1 - s of the
        time into it over its length)."""
        m = self.motion
        if m == GAIT:
            return self._fade_in(self.t_gait)
        if m == STOPPING:
            T = self._t_standing
            s = smoothstep((self.t_gait - self._t_switch) / T)[0] if T > 0.0 else 1.0
            return self._fade_in(self._t_switch) * (1.0 - s)
        return 0.0

    def _fade_in(self, t_gait: float) -> float:
        T = self.traj.periodic_start
        return smoothstep(t_gait / T)[0] if T > 0.0 else 1.0

    def torque_scale(self, t: float) -> float:
        """1 but in the fade (``1 - s(u)``) and after it (0, phase ``done``)."""
        if self.phase == FADE:
            f = 1.0 - smoothstep((t - self._fade_start) / self.fade_time)[0] if self.fade_time > 0 else 0.0
            if f <= 1e-9:
                self.phase = DONE
                self.stop_report["done_t"] = t
                return 0.0
            return f
        return 0.0 if self.phase == DONE else 1.0

    # -- pieces ------------------------------------------------------------------------------
    def _ramp(self, t: float, ref: Reference) -> None:
        T = self.ramp_time
        s, ds, dds = smoothstep(t / T)
        np.multiply(self.delta, s, out=ref.q)
        ref.q += self.q0
        np.multiply(self.delta, ds / T, out=ref.dq)
        np.multiply(self.delta, dds / (T * T), out=ref.ddq)
        ref.t = 0.0
        ref.phase = -1.0  # no gait phase during the ramp

    @property
    def needs_plan(self) -> bool:
        """A stop is pending and its stopping step not chosen yet (the loop calls :meth:`prepare`
        in the slack of the cycle)."""
        return self.stop_pending and self._sel is None and self.motion == GAIT

    def prepare(self) -> None:
        """Choose (or, without a plan, compute) the stopping step of the pending stop, for the
        next cycle on: off the cycle's critical path (it allocates; the joint-space stop takes
        about a millisecond)."""
        ref = Reference()
        self._select(ref, self.t_gait + self.cfg.period)

    def _select(self, ref: Reference, t_g: float) -> None:
        """The stopping step a stop walks from gait time ``t_g`` on."""
        st = None
        ts = t_g
        if isinstance(self.stops, StopTable):
            ts, st = self.stops.select(t_g)
        if st is not None:
            self._sel = (ts, st.trajectory)
            self._t_switch, self._t_standing = ts, st.t_standing
            self.q_hold = st.trajectory.q[-1].copy()
            self.stop_report.update(planner="dcm", step=st.step, switch_t_gait=ts,
                                    stopping_s=st.t_standing)
            return
        self.traj.sample_into(t_g, ref)
        js = JointStop(ref.q, ref.dq, ref.ddq, self.q_stand, self.cfg.start_speed * self.v_lim,
                       dt=self.traj.dt)
        self._sel = (t_g, js)
        self._t_switch, self._t_standing = t_g, js.T
        self.q_hold = self.q_stand.copy()
        self.stop_report.update(planner="joint", switch_t_gait=t_g, stopping_s=js.T)

    def _standing_from(self, t: float) -> None:
        if self.phase in (RAMP, GAIT, STOPPING):
            self.phase = STANDING
        self.stop_report["standing_t"] = t
