"""PD law: the closed form, and no NaN torque for non-finite input."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from exowalk.config.control import PDConfig
from exowalk.control import Controller
from exowalk.control.pd import PDController
from exowalk.planning import Reference

vec = arrays(np.float64, 6, elements=st.floats(-10, 10))
anyvec = arrays(np.float64, 6, elements=st.floats(allow_nan=True, allow_infinity=True))


@given(vec, vec, vec, vec)
@settings(max_examples=100, deadline=None)
def test_pd_closed_form(q, dq, qd, dqd):
    c = PDController()
    cfg = PDConfig()
    tau = c.step(0.0, q, dq, Reference(q=qd, dq=dqd))
    expect = -np.array(cfg.K_cp) * (q - qd) - np.array(cfg.K_cd) * (dq - dqd)
    assert np.allclose(tau, expect, rtol=1e-12, atol=1e-12)


@given(anyvec, anyvec)
@settings(max_examples=100, deadline=None)
def test_pd_never_nan(q, dq):
    c = PDController()
    tau = c.step(0.0, q, dq, Reference())
    assert np.isfinite(tau).all()
    if not ((np.abs(q) < 1e6).all() and (np.abs(dq) < 1e6).all()):
        assert np.all(tau == 0.0) and c.signals()["input_fault"][0] == 1.0
    else:
        assert c.signals()["input_fault"][0] == 0.0


def test_protocol():
    assert isinstance(PDController(), Controller)
