"""The heel lift (gait.heel_lift, planning/ankle.py): its shape, and a plan with it is the plan
without it plus exactly that shape over each swing, lift-off and landing untouched."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import config_from_dict
from exowalk.errors import ExowalkError
from exowalk.planning import plan_gait
from exowalk.planning.ankle import HEEL_FALL, HEEL_RISE, heel_lift


def test_shape_is_zero_at_both_ends_and_one_between():
    B, Bd, Bdd = heel_lift(np.array([0.0, HEEL_FALL[1], 0.9, 1.0]))
    assert np.all(B == 0.0) and np.all(Bd == 0.0) and np.all(Bdd == 0.0)
    B, Bd, Bdd = heel_lift(np.linspace(HEEL_RISE[1], HEEL_FALL[0], 11))
    assert np.all(B == 1.0) and np.all(Bd == 0.0) and np.all(Bdd == 0.0)


@settings(max_examples=40, deadline=None)
@given(u=st.floats(0.01, 0.99))
def test_derivatives_are_the_shapes(u):
    h = 1e-6
    B, Bd, Bdd = heel_lift(np.array([u - h, u, u + h]))
    assert Bd[1] == pytest.approx((B[2] - B[0]) / (2 * h), abs=1e-6)
    assert Bdd[1] == pytest.approx((Bd[2] - Bd[0]) / (2 * h), abs=2e-3)  # |Bdd| reaches ~670
    assert 0.0 <= B[1] <= 1.0


def test_plan_with_the_lift_is_the_plan_plus_the_shape():
    H = 0.04
    base = {"gait": {"enforce_drive_limits": False}}  # the same timing for both plans
    p0 = plan_gait(config_from_dict(base))
    p1 = plan_gait(config_from_dict({"gait": {"enforce_drive_limits": False, "heel_lift": H}}))
    t = np.asarray(p0.signals["t"])
    for side in "lr":
        d = np.asarray(p1.signals[side + "ankle_z"]) - np.asarray(p0.signals[side + "ankle_z"])
        want = np.zeros_like(t)
        for f in p0.meta["footsteps"]:
            if f["swing_side"][0] != side:
                continue
            sw = (t >= f["swing_start"]) & (t < f["swing_end"])
            want[sw] = H * heel_lift((t[sw] - f["swing_start"]) / (f["swing_end"] - f["swing_start"]))[0]
        assert np.allclose(d, want, atol=1e-9)
        assert d.max() == pytest.approx(H, abs=1e-9)
        # x and y of the ankle are untouched
        for c in "xy":
            assert np.array_equal(p1.signals[f"{side}ankle_{c}"], p0.signals[f"{side}ankle_{c}"])


def test_default_plan_has_no_lift_and_a_bad_value_is_refused():
    assert config_from_dict({}).gait.heel_lift == 0.0
    with pytest.raises(ExowalkError, match="gait.heel_lift"):
        config_from_dict({"gait": {"heel_lift": -0.01}})
