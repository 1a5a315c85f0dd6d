"""The stopping step: from walking to standing, planned with the DCM (the weight shift run backwards).

A stop requested during the walk lets the current step finish. It takes over at the start of
the double support that ends step ``i`` (gait time ``t_s = t_end_i - T_t/2``: both feet are on
the ground, the DCM is on step ``i``'s eq. 8 path); from there, in gait time:

1. the smoothing window ``[t_s, t_s + T_t]`` (eqs. 10-11): from step ``i``'s state to the
   stopping step's reference, ``zeta_B`` the chord midpoint (as in :mod:`~exowalk.planning.dcm`);
2. the *stopping step* ``[t_end_i + T_t/2, t_f]``, ``t_f = t_end_i + T_S0`` (the initial step's
   duration): stance on the foot that has just landed, ``p = p_(i+1)``, constant ZMP ``p``
   (eq. 8) and end-of-step DCM ``zeta(t_f) = m``, the middle of the two feet once they stand
   side by side: ``zeta(t) = p + exp(omega (t - t_f)) (m - p)``. The trailing foot swings from
   its foothold ``p_i`` to beside the stance foot (the initial step's swing shape and height,
   :func:`~exowalk.planning.ankle.swing_shape`, over the same ``T_S0 - T_t/2``);
3. the *weight shift backwards* ``[t_f, t_f + T_w]``: the sixth-degree polynomial of eqs. 10-11
   from the stopping step's state at ``t_f`` to ``m`` at rest (``zetad = zetadd = 0``). Its free
   middle value ``zeta_B`` is chosen, per coordinate, so that the COM of eq. 6 arrives at ``m``
   too (``x(t_f + T_w)`` is affine in ``zeta_B``): at ``t_f + T_w`` the DCM and the COM are both
   at ``m`` and at rest, ``xd = omega (zeta - x) = 0`` -- standing, the plan's initial pose
   (both feet side by side, COM between them) moved forward. This is the start's weight shift,
   whose ``zeta_B`` puts the COM on the walk's orbit, run in reverse. If the tuned ``zeta_B``
   would take the ZMP ``zeta - zetad / omega`` out of the two feet's hull, the chord midpoint is
   used instead and the COM reaches ``m`` as ``exp(-omega t)``: the plan then continues with
   ``zeta = m`` until ``|x - m| < 0.1 mm``.

A stop requested during the weight shift (before the initial step's swing) does not walk a
step: at the next switch time on a grid of ``T_w / 10`` the weight shift backwards starts
from the state there (the feet have not moved).

The COM (eq. 6) is chained from the gait's own COM at ``t_s``, the pelvis height comes from the
same rule as the walk's (:func:`~exowalk.planning.pelvis.pelvis_height` or ``gait.pelvis_height``)
and the joints from the closed-form IK with exact rates (:func:`~exowalk.planning.ik.leg_ik`),
so angles, rates and accelerations continue the walk's at ``t_s`` (the DCM is C^2 there). Times
are stretched by ``k`` as the walk's are.

Joint angles do not depend on the forward position, so the stopping steps of the repeated
cycle repeat every two steps: :class:`StopTable` plans, before the loop starts, one stopping
step per switch time of the weight shift and per step up to two steps into the repeated cycle,
and maps a later request to the one of the same parity ``m`` cycles earlier. Each planned stop
is checked against the trajectory it splices into (its first sample must be the walk's); one that
does not match (a plan retimed or corrected after planning) is left out and the request gets
the joint-space stop of :class:`JointStop` instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.joints import JOINTS
from exowalk.planning import dcm, ik, smoothing
from exowalk.planning.ankle import swing_shape
from exowalk.planning.pelvis import pelvis_height
from exowalk.reference import JointTrajectory

RAMP_PEAK = 1.875  # max ds/du of the minimum-jerk quintic
SETTLE_TOL = 1e-4  # [m] |x - m| at which the COM counts as arrived (midpoint fallback only)
SHIFT_GRID = 10  # switch times per weight shift


@dataclass(frozen=True, eq=False)
class StoppingStep:
    """A planned stop: the reference from ``t_switch`` (stretched gait time) until standing.

    ``trajectory`` starts at ``t_switch`` (its time 0) and ends holding the standing pose
    (velocity and acceleration zero) from ``t_standing`` on (relative to ``t_switch``);
    ``feet`` are the final ankle positions (left, right: x, y [m]) and ``signals`` the planned
    DCM, COM, ZMP and ankles (stretched time ``t`` from ``t_switch``)."""

    t_switch: float
    trajectory: JointTrajectory
    t_standing: float
    feet: np.ndarray
    signals: dict
    step: int  # the step it finishes (-1: from the weight shift)


def _poly_coefficients(T: float, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """(7, 2) polynomial of eqs. 10-11 from states A, C (3, 2) with middle value B (2,)."""
    rows = np.stack([A[0], B, C[0], A[1], C[1], A[2], C[2]], axis=-1)  # (2, 7)
    return smoothing.coefficients(T, rows).T


def _step_state(p: np.ndarray, zE: np.ndarray, t_end: float, t: float, w: float) -> np.ndarray:
    e = math.exp(w * (t - t_end)) * (zE - p)
    return np.stack([p + e, w * e, w * w * e])


def _ankles(t: np.ndarray, stance: np.ndarray, swing_from: np.ndarray, swing_to_x: float,
            t0: float, shape, ankle_height: float):
    """Stance ankle fixed, swing ankle along ``shape`` from ``t0``; (pos, vel, acc) (N, 3) each."""
    n = len(t)
    st = (np.tile([stance[0], stance[1], ankle_height], (n, 1)), np.zeros((n, 3)), np.zeros((n, 3)))
    pos = np.tile([swing_from[0], swing_from[1], ankle_height], (n, 1))
    vel, acc = np.zeros((n, 3)), np.zeros((n, 3))
    if shape is not None:
        s = t - t0
        sel = (s >= 0.0) & (s <= shape.duration)
        travel = swing_to_x - swing_from[0]
        ss = s[sel]
        pos[sel, 0] = swing_from[0] + travel * shape.x(ss)
        vel[sel, 0] = travel * shape.x(ss, 1)
        acc[sel, 0] = travel * shape.x(ss, 2)
        pos[sel, 2] = ankle_height + shape.z(ss)
        vel[sel, 2] = shape.z(ss, 1)
        acc[sel, 2] = shape.z(ss, 2)
        pos[s > shape.duration, 0] = swing_to_x
    return st, (pos, vel, acc)


def _reference(w: float, b: float, t0, L, a, c, x0) -> dcm.DCMReference:
    a, c, L = np.asarray(a), np.asarray(c), np.asarray(L, dtype=np.float64)
    q = dcm.particular_com(a, w)
    k, _ = dcm._chain(a, c, q, L, w, x0)
    kind = np.array([1 if np.any(ci != 0.0) else 2 for ci in c], dtype=np.int64)
    n = len(L)
    return dcm.DCMReference(w=w, b=b, t0=np.asarray(t0, dtype=np.float64), L=L, a=a, c=c, q=q, k=k,
                            kind=kind, step=np.full(n, -1), x0=np.asarray(x0, dtype=np.float64),
                            periodic_piece=0, pieces_per_cycle=n, zeta_B0=np.zeros(2),
                            orbit_error=np.zeros(2))


def _shift_back(w, A, m, Tw, pre_a, pre_c, pre_L, x_start, box):
    """Coefficients of the weight shift backwards from state ``A`` to ``m`` at rest; ``zeta_B``
    tuned so the COM (chained over the ``pre`` pieces from ``x_start``) arrives at ``m``.
    Returns (coefficients (7, 2), tuned: bool)."""
    C = np.stack([m, np.zeros(2), np.zeros(2)])
    lo = _poly_coefficients(Tw, A, np.zeros(2), C)
    hi = _poly_coefficients(Tw, A, np.ones(2), C)

    def x_end(a0):
        a = np.concatenate([pre_a, a0[None]])
        cc = np.concatenate([pre_c, np.zeros((1, 2))])
        L = np.concatenate([pre_L, [Tw]])
        return dcm._chain(a, cc, dcm.particular_com(a, w), L, w, x_start)[1]

    xl, xh = x_end(lo), x_end(hi)
    zB = (m - xl) / (xh - xl)
    tuned = lo + zB * (hi - lo)
    centred = tuned.copy()
    centred[0] -= m
    if dcm._zmp_inside(centred, Tw, w, box):
        return tuned, True
    mid = 0.5 * (A[0] + m)
    return _poly_coefficients(Tw, A, mid, C), False


def _joints(cfg: ExowalkConfig, tau: np.ndarray, ev: dict, ank: dict, k: float):
    """Joint angles / rates / accelerations (stretched time) from the COM and ankle jets, as
    the walk's ``_evaluate`` does."""
    g, body = cfg.gait, cfg.body
    l1, l2 = body.thigh_length, body.shank_length
    a = 0.5 * body.hip_spacing
    x, xd, xdd = ev["x"], ev["xd"], ev["xdd"]
    n = len(tau)
    if g.pelvis_height is None:
        zj = pelvis_height((x, xd, xdd), ank, a, body.ankle_height, g.max_leg_extension * (l1 + l2),
                           g.pelvis_smoothing)
    else:
        zj = (np.full(n, float(g.pelvis_height)), np.zeros(n), np.zeros(n))
    P = (np.column_stack([x, zj[0]]), np.column_stack([xd, zj[1]]), np.column_stack([xdd, zj[2]]))
    angles = {}
    for side, key in ((1, "l"), (-1, "r")):
        off = np.array([0.0, side * a, 0.0])
        r = (ank[key][0] - (P[0] + off), ank[key][1] - P[1], ank[key][2] - P[2])
        roll, hip, knee = ik.leg_ik(r, side, l1, l2, field="stopping step")
        angles[key + "hr"], angles[key + "hp"], angles[key + "kp"] = roll, hip, knee
    q = np.column_stack([angles[j][0] for j in JOINTS])
    dq = np.column_stack([angles[j][1] for j in JOINTS]) / k
    ddq = np.column_stack([angles[j][2] for j in JOINTS]) / (k * k)
    return q, dq, ddq, zj[0]


def plan_stop(plan, cfg: ExowalkConfig, step: int, t_shift: float | None = None) -> StoppingStep:
    """The stop after step ``step`` (``>= 0``) of ``plan`` (a ``GaitPlan``), or, with
    ``step = -1``, the weight shift backwards from gait time ``t_shift`` (unstretched, inside
    the weight shift)."""
    g, body = cfg.gait, cfg.body
    fs, ref = plan.footsteps, plan.reference
    k = float(plan.meta.get("stretch", g.stretch))
    w, b = ref.w, ref.b
    dt = g.dt / k  # the grid of the stretched trajectory, in gait time
    ht = 0.5 * g.T_t
    T0, Tw = g.initial_step.T_S, g.weight_shift
    a = fs.half_spacing
    box = (0.5 * body.foot_length, a + 0.5 * body.foot_width)
    if step < 0:
        assert t_shift is not None, "the weight shift back (step = -1) needs t_shift"
        ts = float(t_shift)
        ev0 = ref.evaluate(np.array([ts]))
        A = np.stack([ev0["zeta"][0], ev0["zetad"][0], ev0["zetadd"][0]])
        m = np.array([0.0, 0.0])
        x_s = ev0["x"][0]
        sh, tuned = _shift_back(w, A, m, Tw, np.zeros((0, 7, 2)), np.zeros((0, 2)), np.zeros(0), x_s,
                                box)
        t0s, Ls, As, cs = [ts], [Tw], [sh], [np.zeros(2)]
        t_f = ts
        left, right = np.array([0.0, a]), np.array([0.0, -a])
        stance, swing_from, swing_x, t_sw, shape = left, right, right[0], ts, None
    else:
        i = int(step)
        ts = float(fs.t_end[i] - ht)
        ev0 = ref.evaluate(np.array([ts]))
        x_s = ev0["x"][0]
        A = np.stack([ev0["zeta"][0], ev0["zetad"][0], ev0["zetadd"][0]])
        p = fs.p[i + 1]
        m = np.array([p[0], 0.0])
        t_f = float(fs.t_end[i] + T0)
        t1 = float(fs.t_end[i] + ht)
        C = _step_state(p, m, t_f, t1, w)
        win = _poly_coefficients(g.T_t, A, 0.5 * (A[0] + C[0]), C)
        step_a = np.zeros((7, 2))
        step_a[0] = p
        step_c = math.exp(w * (t1 - t_f)) * (m - p)
        A2 = _step_state(p, m, t_f, t_f, w)
        sh, tuned = _shift_back(w, A2, m, Tw, np.stack([win, step_a]), np.stack([np.zeros(2), step_c]),
                                np.array([g.T_t, t_f - t1]), x_s, box)
        t0s, Ls, As, cs = [ts, t1, t_f], [g.T_t, t_f - t1, Tw], [win, step_a, sh], [np.zeros(2), step_c,
                                                                                    np.zeros(2)]
        stance = p
        swing_from = np.array([fs.p[i, 0], -p[1]]) if i >= 0 else np.array([0.0, -p[1]])
        swing_x = p[0]
        t_sw = t1
        shape = swing_shape(g.initial_step, t_f - t1)
    # standing: zeta = m, held (the COM arrives exactly when tuned, else settles)
    hold = np.zeros((7, 2))
    hold[0] = m
    t_end = t_f + Tw
    settle = 0.0 if tuned else 20.0 / w
    rf = _reference(w, b, t0s + [t_end], Ls + [max(settle, dt)], As + [hold], cs + [np.zeros(2)], x_s)
    n = int(math.ceil((t_end + settle - ts) / dt - 1e-9)) + 1
    tau = ts + np.arange(n) * dt
    ev = rf.evaluate(tau)
    if not tuned:
        off = np.linalg.norm(ev["x"] - m, axis=1)
        after = np.nonzero((tau >= t_end) & (off < SETTLE_TOL))[0]
        n = int(after[0]) + 1 if len(after) else n
        tau, ev = tau[:n], {key: v[:n] for key, v in ev.items()}
    st, sw = _ankles(tau, stance, swing_from, swing_x, t_sw, shape, body.ankle_height)
    stance_side = "l" if stance[1] > 0 else "r"
    ank = {stance_side: st, ("r" if stance_side == "l" else "l"): sw}
    q, dq, ddq, zp = _joints(cfg, tau, ev, ank, k)
    # the last sample is the standing pose, held: rates exactly zero from there
    dq[-1] = 0.0
    ddq[-1] = 0.0
    q = np.vstack([q, q[-1]])
    dq = np.vstack([dq, np.zeros(6)])
    ddq = np.vstack([ddq, np.zeros(6)])
    dts = g.dt
    traj = JointTrajectory(dts, q, dq, ddq, period=dts, periodic_start=(len(q) - 2) * dts)
    feet = np.array([ank["l"][0][-1, :2], ank["r"][0][-1, :2]])
    zmp = ev["zeta"] - ev["zetad"] / w
    signals = {"t": (tau - ts) * k, "dcm": ev["zeta"], "com": ev["x"], "zmp": zmp, "pelvis_z": zp,
               "lankle": ank["l"][0], "rankle": ank["r"][0], "middle": m, "tuned": tuned}
    return StoppingStep(k * ts, traj, (n - 1) * dts, feet, signals, step if step >= 0 else -1)


class JointStop:
    """The joint-space stop (no DCM plan): from the reference ``(q, dq, ddq)`` at the request to
    ``q_stand`` at rest along the quintic with those end conditions, over the shortest of
    ``T_0 1.25^n`` (``T_0`` the ramp's rule; whole periods) whose peak speed stays below
    ``max(speed, |dq|)`` per joint (no joint faster than the share ``speed`` of its limit or than
    it already is); if none does, the one with the smallest peak."""

    def __init__(self, q0, dq0, ddq0, q_stand, speed: np.ndarray, T_min: float = 0.5, dt: float = 0.001):
        q0, dq0, ddq0 = (np.asarray(v, dtype=np.float64) for v in (q0, dq0, ddq0))
        q1 = np.asarray(q_stand, dtype=np.float64)
        bound = np.maximum(speed, np.abs(dq0)) * (1.0 + 1e-9)
        T0 = max(T_min, float(np.max(RAMP_PEAK * np.abs(q1 - q0) / speed)))
        # all candidate durations at once (longer is not always slower: the start's velocity
        # carries on): coefficients (6, n_T, joints), speeds on 33 points of each
        Ts = T0 * 1.25 ** np.arange(13)[:, None]
        c = self._coef(q0, dq0, ddq0, q1, Ts)
        s = np.linspace(0.0, 1.0, 33)[:, None, None] * Ts
        v = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
        ratio = (np.abs(v) / bound).max(axis=(0, 2))
        ok = np.nonzero(ratio <= 1.0)[0]
        T = float(Ts[ok[0], 0] if len(ok) else Ts[int(np.argmin(ratio)), 0])
        self.T = math.ceil(T / dt - 1e-9) * dt
        self.c = self._coef(q0, dq0, ddq0, q1, self.T)
        self.q_stand = q1.copy()

    @staticmethod
    def _coef(q0, v0, a0, q1, T):
        """Quintic per joint: q(0) = q0, q'(0) = v0, q''(0) = a0; q(T) = q1, q'(T) = q''(T) = 0."""
        c0, c1, c2 = q0, v0, 0.5 * a0
        h = q1 - c0 - c1 * T - c2 * T * T
        hv = -c1 - 2 * c2 * T
        ha = -2 * c2
        c3 = (10 * h - 4 * hv * T + 0.5 * ha * T * T) / T**3
        c4 = (-15 * h + 7 * hv * T - ha * T * T) / T**4
        c5 = (6 * h - 3 * hv * T + 0.5 * ha * T * T) / T**5
        return np.stack(np.broadcast_arrays(c0, c1, c2, c3, c4, c5))

    def sample_into(self, s: float, out) -> None:
        """The reference ``s`` seconds after the request (the standing pose from ``T`` on)."""
        if s >= self.T:
            out.q[:] = self.q_stand
            out.dq[:] = 0.0
            out.ddq[:] = 0.0
            return
        c = self.c
        out.q[:] = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
        out.dq[:] = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
        out.ddq[:] = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))


class StopTable:
    """The stopping steps of a plan, planned ahead (module doc): ``select(t_gait)`` gives the
    one a stop requested at ``t_gait`` walks, with its switch time, without allocating."""

    def __init__(self, plan, cfg: ExowalkConfig, trajectory: JointTrajectory, tol: float = 1e-6):
        g = cfg.gait
        self.k = k = float(plan.meta.get("stretch", g.stretch))
        fs = plan.footsteps
        self.period = trajectory.period
        ps = 0 if abs(g.initial_step.L_S - 0.5 * g.step.L_S) < 1e-12 else 1
        extra = max(0, int(round((trajectory.periodic_start / k - fs.t_end[ps]) / (2.0 * g.step.T_S))))
        self.last = ps + 2 * extra + 3  # steps planned; later ones map onto the last two
        self.shift_end = k * g.weight_shift
        self.shift_times = [k * g.weight_shift * j / SHIFT_GRID for j in range(SHIFT_GRID)]
        self.rejected: list[str] = []
        self.shift_stops: list[StoppingStep | None] = []
        for j in range(SHIFT_GRID):
            self.shift_stops.append(self._checked(plan_stop(plan, cfg, -1, g.weight_shift * j / SHIFT_GRID),
                                                  trajectory, tol))
        self.step_stops: list[StoppingStep | None] = [
            self._checked(plan_stop(plan, cfg, i), trajectory, tol) for i in range(self.last + 1)]
        self.switch = np.array([s.t_switch if s is not None else np.nan for s in self.step_stops])

    def _checked(self, st: StoppingStep, traj: JointTrajectory, tol: float) -> StoppingStep | None:
        q, dq, _ = traj.sample(st.t_switch)
        e = max(float(np.max(np.abs(q - st.trajectory.q[0]))), float(np.max(np.abs(dq - st.trajectory.dq[0]))))
        if e > tol:
            self.rejected.append(f"stop at t={st.t_switch:.3f} s: off the walk by {e:.2e}")
            return None
        return st

    def select(self, t_gait: float) -> tuple[float, StoppingStep | None]:
        """(switch time, stopping step) for a stop requested at ``t_gait`` (stretched gait
        time); ``None`` where no planned stop matches the walk (use :class:`JointStop`)."""
        if t_gait < self.shift_end:
            for j, ts in enumerate(self.shift_times):
                if ts >= t_gait:
                    return ts, self.shift_stops[j]
        sw = self.switch
        for i in range(self.last + 1):
            if sw[i] >= t_gait:
                return float(sw[i]), self.step_stops[i]
        # beyond the planned steps: the last two, whole cycles later (same joint motion)
        P = self.period
        best, st = math.inf, None
        for i in (self.last - 1, self.last):
            t = float(sw[i] + math.ceil((t_gait - sw[i]) / P - 1e-12) * P)
            if t < best:
                best, st = t, self.step_stops[i]
        return best, st
