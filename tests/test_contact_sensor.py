"""The insoles of the ground plant (``plant.ground.contact_sensor``, ``sim._kernels.contact_sense``):
a force threshold with hysteresis and a debounce, noise, a delay; logged as ``contact_l`` / ``contact_r``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.analysis.metrics import of_log
from exowalk.config import config_from_dict
from exowalk.errors import ExowalkError
from exowalk.sim import _kernels as K


def _sense(force: np.ndarray, on: float, off: float, dwell: int, delay: int, noise=None):
    n = len(force)
    G = np.zeros((n, 13))
    G[:, 0] = force
    G[:, 1] = force[::-1]
    noise = np.zeros((n, 2)) if noise is None else noise
    raw, C, count = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(2, dtype=np.int64)
    for k in range(n):
        K.contact_sense(G, k, noise, on, off, dwell, count, raw, delay, C)
    return raw, C


def test_a_step_of_force_switches_after_the_debounce_and_shows_after_the_delay():
    f = np.r_[np.zeros(50), np.full(100, 300.0), np.zeros(100)]
    raw, C = _sense(f, on=50.0, off=30.0, dwell=20, delay=10)
    on_raw = np.flatnonzero(raw[:, 0])[0]
    assert on_raw == 50 + 20 - 1  # the 20th tick above the threshold
    off_raw = on_raw + np.flatnonzero(raw[on_raw:, 0] == 0)[0]
    assert off_raw == 150 + 20 - 1
    assert np.array_equal(C[10:, 0], raw[:-10, 0]) and np.all(C[:10, 0] == raw[0, 0])


def test_hysteresis_keeps_contact_between_the_two_thresholds():
    f = np.r_[np.zeros(10), np.full(30, 100.0), np.full(60, 40.0), np.full(30, 20.0)]
    raw, _ = _sense(f, on=50.0, off=30.0, dwell=5, delay=0)
    assert raw[60, 0] == 1.0  # 40 N: below on, above off: still in contact
    assert raw[-1, 0] == 0.0
    raw2, _ = _sense(np.full(60, 40.0), on=50.0, off=30.0, dwell=5, delay=0)
    assert not raw2[:, 0].any()  # 40 N never makes contact from the air


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 500), min_size=5, max_size=200), st.integers(1, 10), st.integers(0, 10))
def test_no_contact_shorter_than_the_debounce(forces, dwell, delay):
    raw, C = _sense(np.array(forces), on=50.0, off=30.0, dwell=dwell, delay=delay)
    for col in raw.T:
        d = np.flatnonzero(np.diff(col))  # every change of state
        assert np.all(np.diff(d) >= dwell)  # a state, once entered, lasts at least the debounce
    assert set(np.unique(C)) <= {0.0, 1.0}


def test_release_above_threshold_is_refused_with_the_key():
    with pytest.raises(ExowalkError, match="contact_sensor"):
        config_from_dict({"plant": {"ground": {"contact_sensor": {"threshold_bw": 0.02, "release_bw": 0.04}}}})


@pytest.mark.slow
def test_the_ground_walk_logs_the_insoles_and_they_follow_the_loaded_foot():
    from exowalk.control.registry import make_controller
    from exowalk.planning import plan_gait
    from exowalk.sim.loop import simulate

    cfg = config_from_dict({"plant": {"condition": "ground"}})
    plan = plan_gait(cfg)
    log = simulate(cfg, make_controller("pd-matched", cfg, plan.trajectory), plan.trajectory, duration=4.0, plan=plan)
    c, W = log.plant_columns, log.ground["weight_n"]
    cs = cfg.plant.ground.contact_sensor
    lag = int(round((cs.delay_s + cs.debounce_s) * cfg.control.rate_hz))
    assert c["contact_l"][0] == 1.0 and c["contact_r"][0] == 1.0  # he starts standing on both feet
    for s in "lr":
        on, f = c[f"contact_{s}"], c[f"grf_{s}_z"]
        assert set(np.unique(on)) <= {0.0, 1.0}
        loaded = f > 0.1 * W  # well above the threshold: the sensor says contact, the lag later
        idx = np.flatnonzero(loaded[:-lag - 1] & loaded[lag:-1])
        assert on[idx + lag].mean() > 0.95
    m = of_log(log)["ground"]
    assert 0.0 <= m["swing_loaded_share"] <= 1.0 and m["contact_swing_share"] is not None
