"""D(t) is periodic with T, D_d(t) is seeded, band-limited and has the configured RMS."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config.plant import DisturbanceConfig
from exowalk.model.disturbances import nonperiodic, periodic


@given(st.floats(0.5, 10.0), st.floats(0.0, 100.0))
@settings(max_examples=50, deadline=None)
def test_periodic_repeats_with_T(T, t0):
    cfg = DisturbanceConfig()
    t = t0 + np.linspace(0.0, T, 17)
    assert np.allclose(periodic(t, T, cfg), periodic(t + T, T, cfg), atol=1e-9)


def test_periodic_closed_form():
    amp = [[1.0, 0.0], [0.0, 2.0]] + [[0.0, 0.0]] * 4
    ph = [[0.3, 0.0], [0.0, -0.2]] + [[0.0, 0.0]] * 4
    cfg = DisturbanceConfig(periodic_amplitude=amp, periodic_phase=ph)
    T, t = 2.6, np.linspace(0, 5, 101)
    D = periodic(t, T, cfg)
    assert np.allclose(D[:, 0], np.sin(2 * np.pi * t / T + 0.3))
    assert np.allclose(D[:, 1], 2 * np.sin(4 * np.pi * t / T - 0.2))
    assert np.all(D[:, 2:] == 0)


def test_nonperiodic_is_seeded():
    cfg = DisturbanceConfig()
    a, b, c = nonperiodic(5000, 1e-3, cfg, 1), nonperiodic(5000, 1e-3, cfg, 1), nonperiodic(5000, 1e-3, cfg, 2)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_noise_rms_and_band_limit():
    cfg = DisturbanceConfig(bump_rate_hz=0.0, noise_cutoff_hz=5.0)
    n, dt = 60000, 1e-3
    x = nonperiodic(n, dt, cfg, 0)
    assert np.allclose(np.sqrt(np.mean(x**2, axis=0) - np.mean(x, axis=0) ** 2), cfg.noise_rms, rtol=1e-9)
    f = np.fft.rfftfreq(n, dt)
    P = np.abs(np.fft.rfft(x[:, 0])) ** 2
    assert P[f > 50.0].sum() < 1e-3 * P.sum()  # 2nd-order low-pass: -40 dB/decade


def test_bumps_have_the_configured_peak():
    cfg = DisturbanceConfig(noise_rms=[0.0] * 6, bump_rate_hz=2.0, bump_duration=0.1)
    x = nonperiodic(20000, 1e-3, cfg, 5)
    peaks = np.abs(x).max(axis=0)
    # peaks are bump_amplitude (bumps may overlap: up to a small multiple)
    assert np.all(peaks >= 0.99 * np.array(cfg.bump_amplitude))
    assert np.all(peaks <= 4.0 * np.array(cfg.bump_amplitude))


def test_bad_disturbance_config():
    with pytest.raises(ValueError, match="periodic_amplitude"):
        DisturbanceConfig(periodic_amplitude=[[1.0]] * 5)
    with pytest.raises(ValueError, match="noise_rms"):
        DisturbanceConfig(noise_rms=[-1.0] + [0.0] * 5)
