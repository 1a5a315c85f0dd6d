"""Closed-form leg IK: FK(IK(x)) = x, IK(FK(q)) = q, exact rates, unreachable poses."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.errors import ExowalkError
from exowalk.planning import ik

L1, L2 = 0.432, 0.444


@given(
    side=st.sampled_from([1, -1]),
    d=st.floats(0.1, 0.995),
    az=st.floats(-0.9, 0.9),  # forward tilt of the hip-ankle line [rad]
    el=st.floats(-0.5, 0.5),  # sideways tilt [rad]
)
@settings(max_examples=200, deadline=None)
def test_fk_of_ik_returns_the_ankle(side, d, az, el):
    reach = d * (L1 + L2)
    if reach <= abs(L1 - L2) * 1.01:
        return
    r = reach * np.array([np.sin(az), np.cos(az) * np.sin(el), -np.cos(az) * np.cos(el)])
    q = ik.ik_angles(r, side, L1, L2)[0]
    assert np.all(np.isfinite(q)) and q[2] >= 0.0
    assert np.allclose(ik.leg_fk(*q, side, L1, L2), r, atol=1e-12)


@given(side=st.sampled_from([1, -1]), roll=st.floats(-0.4, 0.4), hip=st.floats(-0.6, 1.2),
       knee=st.floats(0.02, 2.0))
@settings(max_examples=200, deadline=None)
def test_ik_of_fk_returns_the_angles(side, roll, hip, knee):
    r = ik.leg_fk(roll, hip, knee, side, L1, L2)
    if r[2] >= -0.05:
        return  # ankle at or above the hip: outside the walking workspace
    q = ik.ik_angles(r, side, L1, L2)[0]
    assert np.allclose(q, [roll, hip, knee], atol=1e-9)


def test_hip_roll_signs():
    # abduction (+) moves the left foot to +y and the right foot to -y
    assert ik.leg_fk(0.1, 0.0, 0.0, 1, L1, L2)[1] > 0
    assert ik.leg_fk(0.1, 0.0, 0.0, -1, L1, L2)[1] < 0
    # flexion moves the ankle forward, knee flexion moves it back
    assert ik.leg_fk(0.0, 0.3, 0.0, 1, L1, L2)[0] > 0
    assert ik.leg_fk(0.0, 0.0, 0.3, 1, L1, L2)[0] < 0


def test_rates_are_derivatives_of_the_angles():
    """Velocities and accelerations from the jets equal finite differences of the angles."""
    t = np.linspace(0.0, 2.0, 4001)
    h = t[1] - t[0]
    wv = np.array([2.0, 3.0, 1.5])
    amp = np.array([0.2, 0.06, 0.05])
    r0 = np.array([0.05, 0.02, -0.8])
    r = r0 + amp * np.sin(wv * t[:, None])
    rd = amp * wv * np.cos(wv * t[:, None])
    rdd = -amp * wv * wv * np.sin(wv * t[:, None])
    for side in (1, -1):
        for jet in ik.leg_ik((r, rd, rdd), side, L1, L2):
            q, dq, ddq = jet
            assert np.abs(np.gradient(q, h)[2:-2] - dq[2:-2]).max() < 1e-5
            assert np.abs(np.gradient(dq, h)[2:-2] - ddq[2:-2]).max() < 1e-4


def test_unreachable_raises():
    r = np.array([[0.3, 0.0, -0.85]])
    z = np.zeros_like(r)
    with pytest.raises(ExowalkError, match="reach"):
        ik.leg_ik((r, z, z), 1, L1, L2, field="gait.pelvis_height")
    with pytest.raises(ExowalkError):
        ik.leg_ik((np.array([[0.0, 0.0, 0.2]]), z, z), 1, L1, L2)
