"""Rule 5 of the model design (docs/tuning.md): a change of walking speed.

The speed tables are the model's inverse dynamics split by how it scales with the speed; the
kernel's feedforward at a retimed reference moves by exactly the model's torque difference; a
step in the speed holds the learning for the loop's settling time; and on the MuJoCo plant the
per-cycle RMSE is back within 20 % of its value before a k = 1.25 change in the second cycle.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig
from exowalk.control.design import settling_time
from exowalk.control.model_build import make_model_arc, model_design
from exowalk.model.nominal import nominal_model
from exowalk.planning import plan_gait
from exowalk.reference import Reference

CFG = ExowalkConfig()
TR = plan_gait(CFG).trajectory
BUNDLE = model_design(CFG, TR)
NM = nominal_model(CFG)
BINS = BUNDLE.speed_tab.shape[1]


def _plan_state(b: int):
    """The plan's q0, dq0, ddq0 at bin b (phase b / BINS)."""
    r = TR.sample_into(TR.periodic_start + b * TR.period / BINS, Reference())
    return r.q.copy(), r.dq.copy(), r.ddq.copy()


@given(sigma=st.floats(-2.0, 2.0), b=st.integers(0, BINS - 1))
@settings(max_examples=20, deadline=None)
def test_speed_tables_give_the_models_inverse_dynamics_at_any_speed(sigma, b):
    """tau_ID(q0, sigma dq0, sigma^2 ddq0) = G(q0) + sigma V + sigma^2 A (Pinocchio RNEA), any sigma
    (negative: the path walked backwards)."""
    dq0, ddq0, V, A = BUNDLE.speed_tab[:, b]
    q0, dq_r, ddq_r = _plan_state(b)
    assert np.array_equal(dq0, dq_r) and np.array_equal(ddq0, ddq_r)
    G = NM.inverse_dynamics(q0, 0 * q0, 0 * q0)[0]
    want = NM.inverse_dynamics(q0, sigma * dq0, sigma ** 2 * ddq0)[0]
    assert G + sigma * V + sigma ** 2 * A == pytest.approx(want, rel=1e-9, abs=1e-9)


def _first_tick(sigma: float, b: int, speed_rule: bool = True):
    """Torque of a fresh ``rbf`` (the network's feedforward alone) at e = 0 on the plan's path at
    bin b, walked sigma times the plan's speed."""
    c = make_model_arc(CFG, TR, name="rbf", law="none", observer=False, rbf=True, memory="phase",
                       speed_rule=speed_rule)
    q0, dq0, ddq0 = _plan_state(b)
    r = Reference(q=q0, dq=sigma * dq0, ddq=sigma ** 2 * ddq0, phase=b / BINS)
    tau = c.step(TR.periodic_start + 1.0, q0, r.dq, r).copy()
    return tau, float(c.signals()["speed_ratio"][0])


@pytest.mark.parametrize("sigma, b", [(0.8, 137), (1.25, 2600), (0.5, 4100), (1.0, 999)])
def test_feedforward_moves_by_the_models_torque_difference(sigma, b):
    """At e = 0 the torque is the feedforward; off the plan's speed it is the network on the plan's
    state plus tau_ID(sigma) - tau_ID(1) of the model: the sum equals the model at sigma."""
    tau1, s1 = _first_tick(1.0, b)
    tau, s = _first_tick(sigma, b)
    q0, dq0, ddq0 = _plan_state(b)
    d_model = (NM.inverse_dynamics(q0, sigma * dq0, sigma ** 2 * ddq0)
               - NM.inverse_dynamics(q0, dq0, ddq0))[0]
    assert s1 == 1.0 and s == pytest.approx(sigma, rel=1e-12)
    assert tau - tau1 == pytest.approx(d_model, rel=1e-9, abs=1e-9)
    if sigma != 1.0:  # without the rule the network is evaluated off its fit and misses the model
        tau_off, _ = _first_tick(sigma, b, speed_rule=False)
        assert np.max(np.abs(tau_off - tau1 - d_model)) > 10 * np.max(np.abs(tau - tau1 - d_model)) + 1e-6


def test_a_step_in_the_speed_holds_the_learning_for_the_loops_settling_time():
    """The update of (49) is zero from a step in the speed for settle_s (4 / the slowest decay rate
    of rule 3's cubic), then learns again; a constant speed never holds it."""
    d = BUNDLE.design
    for i in range(d.K.size):
        r = np.roots([d.m_max[i], d.K[i] + CFG.plant.drive.viscous[i], d.K[i] * d.Lambda[i],
                      d.omega_o[i] * d.K[i] * d.Lambda[i]])
        assert settling_time(d.m_max[i], d.K[i], d.Lambda[i], CFG.plant.drive.viscous[i], d.omega_o[i]) == \
            pytest.approx(4.0 / np.min(-r.real), rel=1e-12)
    c = make_model_arc(CFG, TR, name="arc-phase", memory="phase")
    dt, t0 = BUNDLE.dt, TR.periodic_start
    ref = Reference()
    n_on = 1500
    n_hold = int(round(d.settle_s.max() / dt))
    held = []
    for k in range(n_on + n_hold + 500):
        sigma = 1.0 if k < n_on else 0.8
        b = (k if k < n_on else n_on + (k - n_on) * 0.8) % BINS
        q0, dq0, ddq0 = _plan_state(int(b))
        ref.q[:], ref.dq[:], ref.ddq[:] = q0, sigma * dq0, sigma ** 2 * ddq0
        ref.phase = int(b) / BINS
        c.step(t0 + k * dt, q0 + 1e-3, ref.dq, ref)  # a constant error: the law always has something to learn
        held.append(np.all(c.signals()["dphi"] == 0.0))
    held = np.array(held)
    assert not held[1:n_on].any()
    k_hold = n_on + np.round(d.settle_s / dt).astype(int)
    assert held[n_on + 1:k_hold.min() - 1].all()
    assert not held[k_hold.max() + 2:].any()


@pytest.mark.slow
def test_speed_change_on_the_mujoco_plant_is_back_within_20_percent_in_two_cycles():
    """Issue 8's target, shortened: four cycles at the plan's speed, then two at k = 1.25 slower
    (gait-locked D, seed 0, phase memory): the second cycle after the change is within 20 % of the
    last one before it."""
    from exowalk.studies.speed_change import speed_change_rows

    rows = speed_change_rows(CFG, TR, "arc-phase", 0, gait_locked=True, memory="phase", after=2)
    r = [row["mean_rmse_deg"] for row in rows]
    assert len(r) == 6 and np.all(np.diff(r[:4]) < 0)
    assert r[5] <= 1.2 * r[3]
