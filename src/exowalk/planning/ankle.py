"""Ankle trajectories by cubic spline through the foot constraints (eqs. 12-13).

The swing ankle of a step moves in the sagittal plane by

    x_f(0) = 0,  x_f(t_X) = L_S / 2,  x_f(T_sw) = L_S        (12)
    z_f(0) = 0,  z_f(t_Z) = h_f,      z_f(T_sw) = 0          (13)

interpolated by a clamped cubic spline (``scipy.interpolate.CubicSpline``, zero velocity at
lift-off and touch-down, so the foot is at rest whenever it is on the ground). ``T_sw`` is the
single-support part of the step (``T_S - T_t`` for a repeated step, ``T_S - T_t/2`` for the
initial one, see :mod:`exowalk.planning.footsteps`); ``t_X`` and ``t_Z`` keep their fraction of
the step (``t_X T_sw / T_S``). The stance ankle is fixed; ``y`` of each ankle stays on its
foot line ``+-hip_spacing/2``; ``z`` of the ankle joint is ``ankle_height + z_f``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline

from exowalk.config import StepConfig
from exowalk.planning.footsteps import LEFT, RIGHT, Footsteps


@dataclass(frozen=True, eq=False)
class SwingShape:
    """Normalised swing: ``x`` goes 0 -> 1 (times the travel), ``z`` 0 -> h_f -> 0 [m]."""

    duration: float
    x: CubicSpline
    z: CubicSpline


def swing_shape(step: StepConfig, duration: float) -> SwingShape:
    """The swing of ``step`` compressed into ``duration`` (cached: splines are immutable)."""
    assert step.t_X is not None and step.t_Z is not None  # StepConfig fills them from T_S
    return _swing_shape(float(step.T_S), float(step.t_X), float(step.t_Z), float(step.h_f),
                        float(duration))


@lru_cache(maxsize=64)
def _swing_shape(T_S: float, t_X: float, t_Z: float, h_f: float, duration: float) -> SwingShape:
    f = duration / T_S
    tX, tZ = t_X * f, t_Z * f
    x = CubicSpline([0.0, tX, duration], [0.0, 0.5, 1.0], bc_type="clamped")
    z = CubicSpline([0.0, tZ, duration], [0.0, h_f, 0.0], bc_type="clamped")
    return SwingShape(duration, x, z)


def _eval(sp: CubicSpline, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return sp(s), sp(s, 1), sp(s, 2)


def ankle_trajectories(fs: Footsteps, shapes: dict[int, SwingShape], ankle_height: float,
                       t: np.ndarray) -> dict[str, np.ndarray]:
    """Positions, velocities, accelerations (N, 3) of both ankles at gait times ``t``:
    keys ``l``, ``ld``, ``ldd``, ``r``, ``rd``, ``rdd``; plus ``l_swing``/``r_swing`` masks."""
    out: dict[str, np.ndarray] = {}
    n = len(t)
    swing_side = -fs.side
    for name, side in (("l", LEFT), ("r", RIGHT)):
        m = swing_side == side
        st, en = fs.swing_start[m], fs.swing_end[m]
        xf, xt, kd = fs.swing_from[m], fs.swing_to[m], fs.swing_kind[m]
        j = np.searchsorted(st, t, side="right") - 1
        jj = np.clip(j, 0, len(st) - 1)
        s = t - st[jj]
        swinging = (j >= 0) & (t < en[jj])
        held_x = np.where(j >= 0, xt[jj], 0.0)
        pos = np.zeros((n, 3))
        vel = np.zeros((n, 3))
        acc = np.zeros((n, 3))
        pos[:, 0] = held_x
        pos[:, 1] = side * fs.half_spacing
        pos[:, 2] = ankle_height
        for kind, shape in shapes.items():
            sel = swinging & (kd[jj] == kind)
            if not sel.any():
                continue
            ss = np.clip(s[sel], 0.0, shape.duration)
            travel = (xt[jj] - xf[jj])[sel]
            X, Xd, Xdd = _eval(shape.x, ss)
            Z, Zd, Zdd = _eval(shape.z, ss)
            pos[sel, 0] = xf[jj][sel] + travel * X
            vel[sel, 0] = travel * Xd
            acc[sel, 0] = travel * Xdd
            pos[sel, 2] = ankle_height + Z
            vel[sel, 2] = Zd
            acc[sel, 2] = Zdd
        out[name], out[name + "d"], out[name + "dd"] = pos, vel, acc
        out[name + "_swing"] = swinging
    return out
