"""The supervisor's numba kernels agree with its Python reference implementation."""

import numpy as np

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware.bus import JointState
from exowalk.hardware.supervisor import Supervisor
from exowalk.joints import N_JOINTS
from exowalk.planning.trajectory import Reference

P = 0.001

# -- the kernel agrees with the reference on random states -------------------------------------------
from hypothesis import given, settings
from hypothesis import strategies as st

_val = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1.99, 2.01]))
_vec = st.lists(_val, min_size=N_JOINTS, max_size=N_JOINTS)
_bools = st.lists(st.booleans(), min_size=N_JOINTS, max_size=N_JOINTS)
_cycle = st.fixed_dictionaries({
    "q": _vec, "dq": _vec, "ref_q": _vec, "ref_dq": _vec, "tau": _vec,
    "fresh": _bools, "fault": _bools, "alive": _bools, "enabled": _bools,
    "estop": st.booleans(), "overrun": st.booleans(), "gap": st.sampled_from([1.0, 1.0, 1.0, 30.0]),
    "settle": st.integers(0, 3),
})


@settings(max_examples=100, deadline=None)
@given(st.lists(_cycle, min_size=1, max_size=6), st.booleans())
def test_kernel_and_python_reference_agree(cycles, armed):
    cfg = HardwareConfig()
    cfg.safety.stale_cycles = 2
    cfg.safety.stuck_cycles = 2
    cfg.max_consecutive_overruns = 1
    a, b = Supervisor(cfg, fast=True), Supervisor(cfg, fast=False)
    for s in (a, b):
        s.armed = armed
    start = 0.0
    for k, c in enumerate(cycles):
        for _ in range(c["settle"] + 1):
            meas = JointState()
            meas.q[:] = c["q"]
            meas.dq[:] = c["dq"]
            meas.fresh[:] = c["fresh"]
            meas.fault[:] = c["fault"]
            meas.alive[:] = c["alive"]
            meas.enabled[:] = c["enabled"]
            meas.error_code[:] = 0x2310
            meas.estop = c["estop"]
            ref = Reference()
            ref.q[:] = np.nan_to_num(c["ref_q"])
            ref.dq[:] = np.nan_to_num(c["ref_dq"])
            tau = np.array(c["tau"]) * 30.0
            start += c["gap"] * P
            outs = [s.step(k, k * P, start, c["overrun"], meas, ref, tau).copy() for s in (a, b)]
            assert a.fired == b.fired
            assert (a.state, a.trip, a.trip_joint) == (b.state, b.trip, b.trip_joint)
            np.testing.assert_equal(a.trip_value, b.trip_value)
            assert (a.sat_mask, a.soft_mask) == (b.sat_mask, b.soft_mask)
            np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12)
            assert np.isfinite(outs[0]).all()
    assert [e.reason for e in a.events] == [e.reason for e in b.events]
