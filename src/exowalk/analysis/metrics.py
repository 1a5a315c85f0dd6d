"""Tracking metrics of Section IV-B (the paper's Fig. 16), pure numpy on arrays.

With e_j(t_k) = q_j(t_k) - q_d,j(t_k) over N samples, in degrees:
    MAE_j  = (1/N) sum_k |e_j(t_k)|,      RMSE_j = sqrt( (1/N) sum_k e_j(t_k)^2 ).
Per gait cycle: the same over each window [t0 + c T, t0 + (c+1) T) of the periodic part
(t0 = ``periodic_start``); the initial step [0, t0) is reported separately; a trailing
partial cycle is left out of the per-cycle lists.
"""

from __future__ import annotations

import numpy as np


def mae_deg(e_rad: np.ndarray, axis: int = 0) -> np.ndarray:
    """Mean absolute error in degrees, MAE = (1/N) sum_k |e(t_k)| (Section IV-B).

    Parameters
    ----------
    e_rad : ndarray
        Tracking errors q - q_d [rad], e.g. (N, 6).
    axis : int, default 0
        The axis of the samples.

    Returns
    -------
    ndarray
        MAE [deg], e.g. (6,).
    """
    return np.rad2deg(np.mean(np.abs(e_rad), axis=axis))


def rmse_deg(e_rad: np.ndarray, axis: int = 0) -> np.ndarray:
    """Root-mean-square error in degrees, RMSE = sqrt((1/N) sum_k e(t_k)^2) (Section IV-B).

    Parameters
    ----------
    e_rad : ndarray
        Tracking errors q - q_d [rad], e.g. (N, 6).
    axis : int, default 0
        The axis of the samples.

    Returns
    -------
    ndarray
        RMSE [deg], e.g. (6,).
    """
    return np.rad2deg(np.sqrt(np.mean(np.square(e_rad), axis=axis)))


def cycle_windows(t: np.ndarray, period: float, periodic_start: float) -> list[tuple[int, int, float]]:
    """(start index, end index, start time) of each whole gait cycle in ``t``."""
    out = []
    if period <= 0 or len(t) == 0:
        return out
    dt = t[1] - t[0] if len(t) > 1 else period
    c = 0
    while True:
        t0 = periodic_start + c * period
        t1 = t0 + period
        if t1 > t[-1] + dt / 2:
            break
        i0 = int(np.searchsorted(t, t0 - dt / 2))
        i1 = int(np.searchsorted(t, t1 - dt / 2))
        if i1 > i0:
            out.append((i0, i1, float(t0)))
        c += 1
    return out


def tracking_metrics(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    joints: tuple[str, ...] | list[str],
    period: float,
    periodic_start: float = 0.0,
) -> dict:
    """MAE, RMSE and max |e| per joint, overall, over the initial step and per gait cycle.

    Parameters
    ----------
    t : ndarray (N,)
        Sample times [s].
    q, qd : ndarray (N, n)
        Measured and desired angles [rad].
    joints : sequence of str
        The column names (``exowalk.JOINTS``).
    period : float
        Gait period T [s]: the windows [t0 + c T, t0 + (c+1) T) of ``per_cycle``.
    periodic_start : float, default 0
        t0 [s]; [0, t0) is reported as ``initial``.

    Returns
    -------
    dict
        ``{"<j>": {"mae_deg", "rmse_deg", "max_abs_deg", "initial": {...}, "per_cycle":
        {"t_start", "mae_deg", "rmse_deg"}}}`` in degrees (the paper's Fig. 16 figures).
    """
    e = np.asarray(q) - np.asarray(qd)
    wins = cycle_windows(np.asarray(t), period, periodic_start)
    i_init = int(np.searchsorted(t, periodic_start - 1e-12)) if periodic_start > 0 else 0
    out = {}
    mae, rmse = mae_deg(e), rmse_deg(e)
    mx = np.rad2deg(np.max(np.abs(e), axis=0)) if len(e) else np.zeros(e.shape[1])
    for i, j in enumerate(joints):
        d = {"mae_deg": float(mae[i]), "rmse_deg": float(rmse[i]), "max_abs_deg": float(mx[i])}
        if i_init > 0:
            d["initial"] = {
                "mae_deg": float(mae_deg(e[:i_init, i])),
                "rmse_deg": float(rmse_deg(e[:i_init, i])),
            }
        d["per_cycle"] = {
            "t_start": [round(w[2], 9) for w in wins],
            "mae_deg": [float(mae_deg(e[a:b, i])) for a, b, _ in wins],
            "rmse_deg": [float(rmse_deg(e[a:b, i])) for a, b, _ in wins],
        }
        out[j] = d
    return out
