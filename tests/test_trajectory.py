"""JointTrajectory: exact on the grid, consistent off it, periodic beyond its end."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.errors import ExowalkError
from exowalk.planning import JointTrajectory, Reference

W = 2 * np.pi / 1.0  # period 1 s


def _sine(dt=0.001, t_end=2.0, start=0.0):
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    ph = W * t[:, None] + np.arange(6)[None, :]
    return JointTrajectory(dt, np.sin(ph), W * np.cos(ph), -W * W * np.sin(ph), 1.0, start)


def test_grid_exact():
    tr = _sine()
    q, dq, ddq = tr.sample(0.5)
    assert np.array_equal(q, tr.q[500]) and np.array_equal(ddq, tr.ddq[500])


@given(st.floats(0.0, 1.999))
@settings(max_examples=50, deadline=None)
def test_offgrid_interpolation_close_to_truth(t):
    tr = _sine()
    q, dq, _ = tr.sample(t)
    ph = W * t + np.arange(6)
    assert np.allclose(q, np.sin(ph), atol=1e-9)
    assert np.allclose(dq, W * np.cos(ph), atol=1e-6)


@given(st.floats(2.0, 100.0))
@settings(max_examples=50, deadline=None)
def test_periodic_beyond_end(t):
    tr = _sine()
    q, _, _ = tr.sample(t)
    assert np.allclose(q, np.sin(W * t + np.arange(6)), atol=1e-6)


def test_sample_into_no_new_arrays():
    tr = _sine()
    ref = Reference()
    ids = (id(ref.q), id(ref.dq), id(ref.ddq))
    tr.sample_into(0.1234, ref)
    assert (id(ref.q), id(ref.dq), id(ref.ddq)) == ids and ref.t == 0.1234


def test_rejects_bad():
    with pytest.raises(ExowalkError):
        JointTrajectory(0.001, np.full((10, 6), np.nan), np.zeros((10, 6)), np.zeros((10, 6)), 0.005, 0)
    with pytest.raises(ExowalkError):
        JointTrajectory(0.001, np.zeros((10, 6)), np.zeros((10, 6)), np.zeros((10, 6)), 1.0, 0)
    with pytest.raises(ExowalkError):
        _sine().sample(-1.0)
