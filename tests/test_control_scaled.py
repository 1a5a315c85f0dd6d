"""control.output_scale: the wrapped controller returns scale x the inner torque, and ARC's
own torque limit is the drive's limit in controller units."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.control.pd import PDController
from exowalk.control.registry import make_controller
from exowalk.control.variants import plant_torque_limit
from exowalk.errors import ExowalkError
from exowalk.planning import Reference
from exowalk.planning.trajectory import JointTrajectory

_W = np.pi  # period 2 s, sampled over 6 s
_PH = _W * np.arange(6001)[:, None] * 0.001 + np.zeros((1, 6))
TRAJ = JointTrajectory(0.001, 0.1 * np.sin(_PH), 0.1 * _W * np.cos(_PH), -0.1 * _W**2 * np.sin(_PH),
                       period=2.0, periodic_start=0.0)

vec = arrays(np.float64, 6, elements=st.floats(-3, 3))


@given(vec, vec, st.floats(0.01, 500))
@settings(max_examples=50, deadline=None)
def test_scaled_pd_is_scale_times_pd(q, dq, scale):
    cfg = config_from_dict({"control": {"output_scale": scale}})
    scaled = make_controller("pd", cfg, TRAJ)
    ref = Reference()
    expect = PDController(cfg.control.pd).step(0.0, q, dq, ref).copy()
    assert np.allclose(scaled.step(0.0, q, dq, ref), scale * expect, rtol=1e-12, atol=1e-12)


def test_arc_limit_in_controller_units():
    paper = {"design": "paper"}  # the units experiment is about the paper's gains
    base = make_controller("arc", config_from_dict({"control": {"arc": paper}}), TRAJ)
    scaled = make_controller("arc", config_from_dict({"control": {"output_scale": 128.0, "arc": paper}}), TRAJ)
    lim = plant_torque_limit(ExowalkConfig())
    q = np.full(6, 1.0)  # far from the reference: the feedback saturates
    ref = Reference()
    assert np.allclose(np.abs(base.step(4.0, q, np.zeros(6), ref)), lim)
    assert np.allclose(np.abs(scaled.step(4.0, q, np.zeros(6), ref)), lim)  # 128 x (lim / 128)
    assert scaled.inner.name == "arc" and "phi" in scaled.signals()


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_scale(bad):
    with pytest.raises(ExowalkError) as e:
        config_from_dict({"control": {"output_scale": bad}})
    assert e.value.field == "control.output_scale"
