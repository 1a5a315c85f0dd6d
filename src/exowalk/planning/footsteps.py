"""Footsteps, support phases and the end-of-step DCM targets (Section II-B/C, Fig. 4).

Timeline in *gait time* (before the time stretch), ``a = hip_spacing / 2``:

- ``[0, T_w]`` weight shift: both feet side by side at ``x = 0``, ``y = +-a`` (double support);
- step 0, the initial step ``[T_w, T_w + T_S0]``: stance on one foot (the other is the
  ``first_swing`` foot), the swing ankle travels ``L_S0`` from side by side to ahead;
- steps ``i >= 1``, duration ``T_S``: stance alternates; the swing ankle travels from its last
  foothold (``L_S / 2`` behind the stance foot) to ``L_S / 2`` ahead, so the footholds advance
  ``L_S / 2`` per step and the whole step cycle is two steps (``2 T_S``).

Each change of support ``t_end_i`` is surrounded by a double support of length ``T_t``
(the smoothing window of eqs. 10-11): the swing of step ``i >= 1`` lasts
``[t_start_i + T_t/2, t_end_i - T_t/2]``; the initial step's swing starts at ``T_w``.

The ZMP of step ``i`` is held constant in the middle of the stance foot, ``p_i``. The end-of-step
DCM targets come from the standard backward recursion

    zeta_E,i = p_{i+1} + exp(-omega T_{i+1}) (zeta_E,i+1 - p_{i+1}),

which is eq. 9 solved for the step's start DCM with ``zeta_d = zeta_E,i``, ``dT = T_i`` and
``p = p_i``: stepping from ``zeta_E,i-1`` with the mid-foot ZMP ``p_i`` for ``T_i`` lands exactly
on ``zeta_E,i`` (eq. 8). The plan looks ``n_ahead`` steps past the end of the walk so the
truncation (``zeta_E = p`` at the last virtual step) is below ``exp(-omega sum T)``, i.e. far
below rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.errors import ExowalkError

LEFT, RIGHT, DOUBLE = 1, -1, 0


@dataclass(frozen=True, eq=False)
class Footsteps:
    """Support phases of the walk, gait time [s], positions [m] (x forward, y left).

    Step ``i``: ``side[i]`` (+1 left, -1 right stance), stance foot / ZMP ``p[i]`` (x, y),
    ``t_start[i]``, ``t_end[i]``; its swing foot moves over ``[swing_start[i], swing_end[i]]``
    from x ``swing_from[i]`` to ``swing_to[i]`` with shape ``swing_kind[i]`` (0 initial,
    1 repeated). ``zeta_E[i]`` is the end-of-step DCM target.
    """

    t_shift: float
    T_t: float
    side: np.ndarray
    p: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray
    swing_start: np.ndarray
    swing_end: np.ndarray
    swing_from: np.ndarray
    swing_to: np.ndarray
    swing_kind: np.ndarray
    zeta_E: np.ndarray
    half_spacing: float

    @property
    def n(self) -> int:
        return len(self.side)

    @property
    def durations(self) -> np.ndarray:
        return self.t_end - self.t_start


def validate(cfg: ExowalkConfig) -> None:
    """Limits of the gait parameters that the config alone cannot see."""
    g = cfg.gait
    T0, T = g.initial_step.T_S, g.step.T_S
    if not g.T_t < T:
        raise ExowalkError(
            "gait.T_t", f"the smoothing window must be shorter than step.T_S={T:g} s, got {g.T_t:g} s"
        )
    if not g.T_t < 2.0 * T0:
        raise ExowalkError(
            "gait.T_t",
            f"half the smoothing window must be shorter than initial_step.T_S={T0:g} s, "
            f"got T_t={g.T_t:g} s",
        )
    if not g.dt < g.duration:
        raise ExowalkError("gait.dt", f"must be shorter than gait.duration={g.duration:g} s")
    for name, v in (("gait.step.h_f", g.step.h_f), ("gait.initial_step.h_f", g.initial_step.h_f)):
        if not v < 0.5 * (cfg.body.thigh_length + cfg.body.shank_length):
            raise ExowalkError(name, f"the ankle lift {v:g} m is more than half the leg length")


def end_of_step_dcm(p: np.ndarray, T: np.ndarray, w: float) -> np.ndarray:
    """Backward recursion for ``zeta_E`` (n, 2); the last target is its own foot (truncation)."""
    n = len(p)
    zE = np.empty_like(p, dtype=np.float64)
    zE[-1] = p[-1]
    decay = np.exp(-w * T)
    for i in range(n - 2, -1, -1):
        zE[i] = p[i + 1] + decay[i + 1] * (zE[i + 1] - p[i + 1])
    return zE


def plan_footsteps(cfg: ExowalkConfig, w: float, t_until: float) -> Footsteps:
    """Footsteps covering gait time ``[0, t_until]`` plus enough look-ahead steps."""
    validate(cfg)
    g, body = cfg.gait, cfg.body
    T0, T = g.initial_step.T_S, g.step.T_S
    a = 0.5 * body.hip_spacing
    half = 0.5 * g.step.L_S
    n_ahead = int(math.ceil(40.0 / (w * T))) + 2
    n_walk = 1 + max(0, int(math.ceil((t_until - g.weight_shift - T0) / T))) + 1
    n = n_walk + n_ahead
    i = np.arange(n)
    s0 = RIGHT if g.first_swing == "left" else LEFT  # stance side of the initial step
    side = np.where(i % 2 == 0, s0, -s0).astype(np.int64)
    x = np.where(i == 0, 0.0, g.initial_step.L_S + (i - 1) * half)
    p = np.stack([x, side * a], axis=1)
    dur = np.where(i == 0, T0, T)
    t_start = g.weight_shift + np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    t_end = t_start + dur
    ht = 0.5 * g.T_t
    swing_start = np.where(i == 0, t_start, t_start + ht)
    swing_end = t_end - ht
    swing_from = np.concatenate([[0.0], x[:-1]])  # the swing foot stood at p_{i-1} (or 0)
    swing_to = np.concatenate([x[1:], [x[-1] + half]])
    kind = np.where(i == 0, 0, 1)
    return Footsteps(
        t_shift=float(g.weight_shift),
        T_t=float(g.T_t),
        side=side,
        p=p,
        t_start=t_start,
        t_end=t_end,
        swing_start=swing_start,
        swing_end=swing_end,
        swing_from=swing_from,
        swing_to=swing_to,
        swing_kind=kind,
        zeta_E=end_of_step_dcm(p, dur, w),
        half_spacing=a,
    )
