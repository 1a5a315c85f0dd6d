"""LIPM / DCM equations (1)-(9), on their own and on the planner's output."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from exowalk.config import config_from_dict
from exowalk.planning import lipm, plan_gait
from exowalk.planning.dcm import integrate_dcm

# the paper's plan as its parameters say (no drive retiming; planning/drive_limits.py)
LITERAL = config_from_dict({"gait": {"enforce_drive_limits": False}})

W = lipm.omega(9.8, 0.73)


@pytest.fixture(scope="module")
def plan():
    return plan_gait(LITERAL)


def test_eigen_decomposition_eqs_2_4():
    A, B = lipm.state_matrices(W)
    V = lipm.eigenbasis(W)
    D = np.linalg.solve(V, A @ V)
    assert np.allclose(D, np.diag([-W, W]), atol=1e-12)
    # the DCM of eq. 5 is the divergent coordinate of eq. 2 up to scale: zeta = 2 * [V^-1 x]_2
    x = np.array([0.3, -0.7])
    assert 2.0 * np.linalg.solve(V, x)[1] == pytest.approx(lipm.dcm(x[0], x[1], W))


@given(z0=st.floats(-1, 1), p=st.floats(-1, 1), t=st.floats(0.0, 1.5))
@settings(max_examples=30, deadline=None)
def test_closed_form_eq8_equals_integration_of_eq7(z0, p, t):
    sol = solve_ivp(lambda _, z: lipm.dcm_velocity(z, p, W), (0.0, t), [z0], rtol=1e-11, atol=1e-12)
    assert lipm.dcm_constant_zmp(z0, p, t, W) == pytest.approx(sol.y[0, -1], rel=1e-8, abs=1e-9)


@given(z=st.floats(-1, 1), zd=st.floats(-1, 1), dT=st.floats(0.05, 1.5))
@settings(max_examples=30, deadline=None)
def test_eq9_zmp_reaches_zeta_d_in_dT(z, zd, dT):
    b = lipm.preview_gain(W, dT)
    p = lipm.zmp_control(zd, z, b)
    assert lipm.dcm_constant_zmp(z, p, dT, W) == pytest.approx(zd, rel=1e-9, abs=1e-9)


def test_identity_5_6_on_plan(plan):
    """eq. 6 via a numerical derivative of the planned COM: xd = omega (zeta - x)."""
    h = plan.meta["dt"] / plan.meta["stretch"]  # gait-time step
    com, dcm = plan.xy("com"), plan.xy("dcm")
    xd = np.gradient(com, h, axis=0)
    err = np.abs(xd[1:-1] - plan.omega * (dcm - com)[1:-1])
    assert err.max() < 1e-5
    # eq. 5 read backwards: zeta = x + xd / omega
    assert np.allclose((com + xd / plan.omega)[1:-1], dcm[1:-1], atol=3e-6)


def test_identity_7_on_plan(plan):
    """eq. 7: zetad = omega (zeta - p) with the ZMP of eq. 9 (numerical derivative of zeta)."""
    h = plan.meta["dt"] / plan.meta["stretch"]
    dcm, zmp = plan.xy("dcm"), plan.xy("zmp")
    zd = np.gradient(dcm, h, axis=0)
    err = np.abs(zd[1:-1] - plan.omega * (dcm - zmp)[1:-1])
    assert err.max() < 1e-4


def test_dcm_is_integral_of_eq7_under_eq9_from_standing(plan):
    """Integrating eq. 7 with the ZMP of eq. 9 from the standing state gives the planned DCM."""
    h = plan.meta["dt"] / plan.meta["stretch"]
    zeta = integrate_dcm(plan.xy("dcm_ref"), np.zeros(2), plan.omega, plan.meta["b"], h)
    assert np.abs(zeta - plan.xy("dcm")).max() < 1e-6
    # and with an adaptive ODE solver on the continuous reference over the first 4 s of gait time
    ref = plan.reference
    b = plan.meta["b"]

    def rhs(t, z):
        ev = ref.evaluate(np.array([t]))
        zeta_d = ev["zeta"][0] + (b - 1.0) * ev["zetad"][0] / plan.omega
        return lipm.dcm_velocity(z, lipm.zmp_control(zeta_d, z, b), plan.omega)

    ts = np.linspace(0.0, 4.0, 9)
    sol = solve_ivp(rhs, (0.0, 4.0), [0.0, 0.0], t_eval=ts, rtol=1e-10, atol=1e-12, max_step=0.01)
    assert np.abs(sol.y.T - ref.evaluate(ts)["zeta"]).max() < 1e-7


def test_com_is_integral_of_eq6_from_standing(plan):
    ref = plan.reference

    def rhs(t, x):
        return lipm.com_velocity(x, ref.evaluate(np.array([t]))["zeta"][0], plan.omega)

    ts = np.linspace(0.0, 8.0, 17)
    sol = solve_ivp(rhs, (0.0, 8.0), [0.0, 0.0], t_eval=ts, rtol=1e-10, atol=1e-12, max_step=0.01)
    assert np.abs(sol.y.T - ref.evaluate(ts)["x"]).max() < 1e-8


def test_com_follows_stride(plan):
    T, s0 = plan.period, plan.periodic_start
    dt = plan.meta["dt"]
    n, i0 = int(round(T / dt)), int(round(s0 / dt))
    com = plan.xy("com")
    adv = com[i0 + n:] - com[i0:-n]
    cfg = LITERAL
    assert np.allclose(adv[:, 0], cfg.gait.step.L_S, atol=1e-9)
    assert np.allclose(adv[:, 1], 0.0, atol=1e-9)
    assert plan.meta["walking_speed_mps"] == pytest.approx(0.66 / 5.2)
