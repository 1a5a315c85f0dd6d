"""The disturbances of eq. 14: periodic D(t) and non-periodic D_d(t), per joint [N m].

Both enter the plant as M q'' + C q' + G + D(t) + D_d(t) = tau, i.e. the plant is pushed by
-(D + D_d). Amplitudes live in ``cfg.plant.disturbance``.

Periodic (Assumption 1, D(t) = D(t - T)), the wearer's periodic interaction torque:
    D_j(t) = sum_{h=1..H} a_{j,h} sin(2 pi h t / T + p_{j,h}).

Non-periodic, seeded:
    D_d,j(t) = n_j(t) + sum_k b_{j,k} beta((t - t_k) / w),
n_j: white Gaussian noise through a 2nd-order Butterworth low-pass at f_c, scaled to RMS
sigma_j over the run; bumps at Poisson times t_k (rate lambda), half-sine beta(s) = sin(pi s)
on 0 <= s <= 1, peak b_{j,k} = +-bump_amplitude_j (random sign).
The same seed gives the same D_d bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt

from exowalk.config.plant import DisturbanceConfig
from exowalk.joints import N_JOINTS


def default_phases(n_harmonics: int) -> np.ndarray:
    """A fixed spread of phases (6, H) so the joints are not all in phase."""
    j = np.arange(N_JOINTS)[:, None]
    h = np.arange(n_harmonics)[None, :]
    return 0.7 * j + 1.3 * h


def periodic(t: np.ndarray, period: float, cfg: DisturbanceConfig) -> np.ndarray:
    """D(t) at times ``t`` (n,) -> (n, 6), periodic with ``period``."""
    a = np.asarray(cfg.periodic_amplitude, dtype=np.float64)  # (6, H)
    H = a.shape[1]
    p = default_phases(H) if cfg.periodic_phase is None else np.asarray(cfg.periodic_phase, dtype=np.float64)
    w = 2.0 * np.pi * np.arange(1, H + 1) / period  # (H,)
    arg = np.asarray(t, dtype=np.float64)[:, None, None] * w[None, None, :] + p[None, :, :]
    return np.einsum("njh,jh->nj", np.sin(arg), a)


def nonperiodic(n: int, dt: float, cfg: DisturbanceConfig, seed: int) -> np.ndarray:
    """D_d at t = k dt, k = 0..n-1 -> (n, 6), seeded."""
    rng = np.random.default_rng(seed)
    warm = int(np.ceil(2.0 / (cfg.noise_cutoff_hz * dt))) + 1  # let the filter settle
    white = rng.standard_normal((n + warm, N_JOINTS))
    fc = min(cfg.noise_cutoff_hz, 0.45 / dt)
    sos = butter(2, fc, btype="low", fs=1.0 / dt, output="sos")
    noise = sosfilt(sos, white, axis=0)[warm:]
    std = noise.std(axis=0)
    std[std == 0.0] = 1.0
    out = noise * (np.asarray(cfg.noise_rms) / std)
    duration = n * dt
    n_bumps = rng.poisson(cfg.bump_rate_hz * duration) if cfg.bump_rate_hz > 0 else 0
    starts = rng.uniform(0.0, duration, n_bumps)
    signs = rng.choice([-1.0, 1.0], size=(n_bumps, N_JOINTS))
    width = max(int(round(cfg.bump_duration / dt)), 1)
    shape = np.sin(np.pi * np.arange(width) / width)
    amp = np.asarray(cfg.bump_amplitude)
    for k in range(n_bumps):
        i0 = int(starts[k] / dt)
        i1 = min(i0 + width, n)
        out[i0:i1] += shape[: i1 - i0, None] * (signs[k] * amp)[None, :]
    return out


def disturbance_table(cfg: DisturbanceConfig, period: float, dt: float, n: int,
                      seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(D, D_d), each (n, 6), at t = k dt; zeros if the disturbances are disabled."""
    if not cfg.enabled:
        z = np.zeros((n, N_JOINTS))
        return z, z.copy()
    t = np.arange(n) * dt
    return periodic(t, period, cfg), nonperiodic(n, dt, cfg, seed)
