"""Step-length variants of a plan, planned before a session for its ``longer``/``shorter`` commands.

A session changes the step length in notches of ``hardware.adjust.step_step``: variant ``j``
walks the share ``l_j = 1 + j step_step`` of the plan's step (``step_min <= l_j <= step_max``),
``j = 0`` the plan itself. Each variant is the plan's config with ``gait.step.L_S`` and
``gait.initial_step.L_S`` times ``l_j`` (the start stays half a step, so the repeated cycle
begins at the same gait event as the plan's), on the plan's timing (``gait.stretch`` fixed to
the plan's, drive-limit retiming off: the session's speed decides the timing, and its own
check replaces the planner's, :func:`speed_peaks`), planned for the start and two cycles.
A step the planner cannot make (beyond the legs' reach, a failed IK, a ZMP outside the feet)
is kept as the planner's one-line reason, which the session gives when it refuses the command.

What a session reads of variant ``j`` is its repeated cycle as a *path*: at the plan's gait
phase ``p`` (in ``[0, 1)``) the variant's sample at ``periodic_start_j + p T_j`` (with the
plan's timing ``T_j = T``). :func:`speed_peaks` gives, per joint, the largest ``|dq|`` of a path
at the plan's speed, and of the minimum-jerk blend between two neighbouring paths over one
step (the blend the session walks when the step changes), so that a command is checked against
the drives before it is accepted: ``speed share x peak <= limit``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.errors import ExowalkError
from exowalk.reference import JointTrajectory

SHARE_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class StepVariant:
    """One step length: its share of the plan's step, its path (None: not plannable) and why."""

    index: int  # j: share = 1 + j step_step
    share: float
    trajectory: JointTrajectory | None
    reason: str = ""  # the planner's refusal, where trajectory is None
    peak: np.ndarray | None = None  # (6,) max |dq| along the cycle at the plan's speed [rad/s]


def variant_config(cfg: ExowalkConfig, share: float, stretch: float) -> ExowalkConfig:
    """The plan's config walking ``share`` of its step on the plan's timing (module doc)."""
    c = cfg.model_copy(deep=True)
    g = c.gait
    g.step.L_S = g.step.L_S * share
    g.initial_step.L_S = g.initial_step.L_S * share
    g.stretch = float(stretch)
    g.enforce_drive_limits = False
    return c


def plan_step_variants(cfg: ExowalkConfig, base: JointTrajectory, stretch: float, step_step: float,
                       lo: float, hi: float, plan_fn=None) -> list[StepVariant]:
    """Variants ``j`` from the shortest to the longest within ``[lo, hi]`` (module doc); the
    plan's own ``base`` is the one of share 1. ``plan_fn(cfg) -> plan`` (default
    :func:`exowalk.planning.plan_gait`)."""
    if plan_fn is None:
        from exowalk.planning import plan_gait as plan_fn
    j_lo = -int(math.floor((1.0 - lo) / step_step + SHARE_TOL))
    j_hi = int(math.floor((hi - 1.0) / step_step + SHARE_TOL))
    out = []
    for j in range(j_lo, j_hi + 1):
        share = 1.0 + j * step_step
        if j == 0:
            out.append(StepVariant(0, 1.0, base, "", path_peak(base)))
            continue
        c = variant_config(cfg, share, stretch)
        try:
            c.gait.duration = min(cfg.gait.duration, base.periodic_start + 2.0 * base.period + 1.0)
            tr = plan_fn(c).trajectory
        except ExowalkError as err:
            out.append(StepVariant(j, share, None, str(err)))
            continue
        if abs(tr.period - base.period) > 1e-6:
            out.append(StepVariant(j, share, None, f"its cycle is {tr.period:.3f} s, the plan's {base.period:.3f} s"))
            continue
        out.append(StepVariant(j, share, tr, "", path_peak(tr)))
    return out


def path_rows(tr: JointTrajectory, phase: np.ndarray) -> np.ndarray:
    """Grid rows of ``tr`` at the gait phases ``phase`` of its repeated cycle (nearest sample)."""
    idx = np.rint((tr.periodic_start + np.mod(phase, 1.0) * tr.period) / tr.dt).astype(np.int64)
    return np.clip(idx, 0, tr.n_samples - 1)


def path_peak(tr: JointTrajectory) -> np.ndarray:
    """Per joint, max |dq| over the repeated cycle."""
    rows = path_rows(tr, np.linspace(0.0, 1.0, int(round(tr.period / tr.dt)), endpoint=False))
    return np.abs(tr.dq[rows]).max(axis=0)


def blend_peak(a: JointTrajectory, b: JointTrajectory, start_phase: float, n: int = 400) -> np.ndarray:
    """Per joint, max |dq| of the blend from path ``a`` to path ``b`` over the half cycle from
    ``start_phase``: ``q = (1 - w) q_a + w q_b``, ``w = s(u)`` the minimum-jerk quintic, so
    ``dq = (1 - w) dq_a + w dq_b + (q_b - q_a) s'(u) / D`` with ``D = T / 2``."""
    u = np.linspace(0.0, 1.0, n)
    ph = start_phase + 0.5 * u
    ra, rb = path_rows(a, ph), path_rows(b, ph)
    w = (u**3 * (10.0 - 15.0 * u + 6.0 * u * u))[:, None]
    dw = (30.0 * u * u * (1.0 - 2.0 * u + u * u))[:, None] / (0.5 * a.period)
    dq = (1.0 - w) * a.dq[ra] + w * b.dq[rb] + (b.q[rb] - a.q[ra]) * dw
    return np.abs(dq).max(axis=0)
