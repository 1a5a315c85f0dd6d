"""Pelvis trajectory: x, y of the COM; a height that keeps both legs within reach.

The LIPM (eq. 1) fixes the COM height ``h`` (it sets ``omega``); it does not say where the
pelvis (the hip joints) is. The pelvis follows the COM horizontally, ``pelvis_xy = x_c``; its
height is chosen from the leg geometry (docs/interpretation.md):

- every leg may extend to ``R = max_leg_extension (thigh + shank)`` from hip to ankle; for a
  horizontal hip-to-ankle distance ``r_h(t)`` this allows the pelvis up to
  ``z_leg(t) = z_ankle(t) + sqrt(R^2 - r_h(t)^2)``;
- the pelvis height is the smooth minimum of the two legs' limits,
  ``z_p = -eps log(exp(-z_l/eps) + exp(-z_r/eps))``, which is below both (so no leg ever
  exceeds ``R``), C-infinity in its inputs, periodic with them, and at most ``eps log 2``
  (``eps = pelvis_smoothing``) below the hard minimum (standing: both legs at
  ``R - eps log 2``).

It dips where a leg is stretched (lift-off of the trailing foot, touch-down of the leading
one) and rises over the stance foot, as a human pelvis does. ``gait.pelvis_height`` fixes it
instead. Rates are exact (jets as in :mod:`exowalk.planning.ik`).
"""

from __future__ import annotations

import numpy as np

from exowalk.errors import ExowalkError

Jet = tuple[np.ndarray, np.ndarray, np.ndarray]


def leg_limit(dx: Jet, dy: Jet, az: Jet, R: float, field: str) -> Jet:
    """``z_ankle + sqrt(R^2 - dx^2 - dy^2)`` with its first two time derivatives."""
    r2 = dx[0] ** 2 + dy[0] ** 2
    worst = float(np.sqrt(r2.max()))
    if not worst < R:
        raise ExowalkError(
            field,
            f"unreachable step: an ankle gets {worst:.3f} m (horizontally) from its hip but the "
            f"legs reach {R:.3f} m (max_leg_extension x (thigh + shank))",
        )
    r2d = 2.0 * (dx[0] * dx[1] + dy[0] * dy[1])
    r2dd = 2.0 * (dx[1] ** 2 + dx[0] * dx[2] + dy[1] ** 2 + dy[0] * dy[2])
    s = np.sqrt(R * R - r2)
    sd = -0.5 * r2d / s
    sdd = -0.5 * r2dd / s - 0.25 * r2d**2 / s**3
    return az[0] + s, az[1] + sd, az[2] + sdd


def soft_min(jets: list[Jet], eps: float) -> Jet:
    """Smooth minimum ``-eps log sum exp(-z_i / eps)`` of jets, with exact derivatives."""
    z = np.stack([j[0] for j in jets])
    zd = np.stack([j[1] for j in jets])
    zdd = np.stack([j[2] for j in jets])
    m = z.min(axis=0)
    e = np.exp(-(z - m) / eps)
    S = e.sum(axis=0)
    w = e / S
    v = m - eps * np.log(S)
    vd = (w * zd).sum(axis=0)
    vdd = (w * zdd).sum(axis=0) - ((w * zd * zd).sum(axis=0) - vd * vd) / eps
    return v, vd, vdd


def pelvis_height(com: Jet, ankles: dict[str, Jet], half_spacing: float, ankle_height: float,
                  R: float, eps: float, field: str = "gait.step.L_S") -> Jet:
    """Height jet of the pelvis for COM jet ``com`` (each (N, 2)) and ankle jets ``ankles``
    (``"l"``, ``"r"``: each (N, 3))."""
    lims: list[Jet] = []
    for key, side in (("l", 1.0), ("r", -1.0)):
        A = ankles[key]
        dx = (A[0][:, 0] - com[0][:, 0], A[1][:, 0] - com[1][:, 0], A[2][:, 0] - com[2][:, 0])
        dy = (A[0][:, 1] - com[0][:, 1] - side * half_spacing, A[1][:, 1] - com[1][:, 1],
              A[2][:, 1] - com[2][:, 1])
        az = (A[0][:, 2], A[1][:, 2], A[2][:, 2])
        lims.append(leg_limit(dx, dy, az, R, field))
    return soft_min(lims, eps)
