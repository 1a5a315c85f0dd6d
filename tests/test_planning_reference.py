"""DCM reference: smoothing polynomial (10)-(11), end-of-step targets, continuity, ZMP in the
support polygon."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from exowalk.config import config_from_dict
from exowalk.planning import plan_gait, smoothing

# the paper's plan as its parameters say (no drive retiming; planning/drive_limits.py)
LITERAL = config_from_dict({"gait": {"enforce_drive_limits": False}})


@pytest.fixture(scope="module")
def plan():
    return plan_gait(LITERAL)


def test_pt_matrix_is_the_papers():
    T = 0.26
    M = smoothing.pt_matrix(T)
    assert M.shape == (7, 7)
    assert list(M[:, 0]) == [1, 0, 0, 0, 0, 0, 0]
    assert M[1, 1] == pytest.approx(T / 2) and M[6, 1] == pytest.approx((T / 2) ** 6)
    assert M[3, 2] == pytest.approx(T**3)
    assert list(M[:, 3]) == [0, 1, 0, 0, 0, 0, 0]
    assert M[2, 4] == pytest.approx(2 * T) and M[6, 4] == pytest.approx(6 * T**5)
    assert list(M[:, 5]) == [0, 0, 2, 0, 0, 0, 0]
    assert M[3, 6] == pytest.approx(6 * T) and M[6, 6] == pytest.approx(30 * T**4)


@given(st.lists(st.floats(-2, 2), min_size=7, max_size=7), st.floats(0.05, 1.5))
@settings(max_examples=40, deadline=None)
def test_polynomial_meets_all_seven_conditions(pb, T):
    pb = np.array(pb)
    c = smoothing.coefficients(T, pb)
    got = [
        smoothing.polyval(c, 0.0), smoothing.polyval(c, T / 2), smoothing.polyval(c, T),
        smoothing.polyval(c, 0.0, 1), smoothing.polyval(c, T, 1),
        smoothing.polyval(c, 0.0, 2), smoothing.polyval(c, T, 2),
    ]
    scale = 1.0 + np.abs(pb).max()
    assert np.allclose(got, pb, atol=1e-8 * scale / min(T, 1.0) ** 2)
    assert np.allclose(smoothing.boundary_conditions(c, T), pb, atol=1e-8 * scale)


def _side_limits(ref, t, eps=1e-9):
    lo, hi = ref.evaluate(np.array([t - eps])), ref.evaluate(np.array([t + eps]))
    return lo, hi


def test_dcm_and_com_c1_across_support_changes(plan):
    """At every window edge and support change, DCM and COM velocity (and acceleration) match."""
    ref, fs = plan.reference, plan.footsteps
    edges = np.concatenate([ref.t0[1:12]])
    assert np.any(np.isclose(edges, fs.t_end[0] - fs.T_t / 2))
    for t in edges:
        lo, hi = _side_limits(ref, t)
        for key, tol in (("zeta", 1e-8), ("zetad", 1e-7), ("zetadd", 1e-6), ("x", 1e-8),
                         ("xd", 1e-7), ("xdd", 1e-6)):
            assert np.allclose(lo[key], hi[key], atol=tol), (t, key)
    # the unsmoothed reference has a corner at the support change; the smoothed one does not
    w = plan.omega
    i = 3
    zl = fs.p[i] + np.exp(-w * 1e-9) * (fs.zeta_E[i] - fs.p[i])
    vel_left = w * (zl - fs.p[i])
    vel_right = w * (fs.zeta_E[i] - fs.p[i + 1])
    assert np.abs(vel_left - vel_right).max() > 0.1


def test_end_of_step_targets_independent_recursion(plan):
    """A separate, short implementation of the standard end-of-step recursion and of eq. 8
    reproduces the planner's reference DCM outside the smoothing windows."""
    fs, w = plan.footsteps, plan.omega
    cfg = LITERAL
    T0, T = cfg.gait.initial_step.T_S, cfg.gait.step.T_S
    a = cfg.body.hip_spacing / 2
    n = 40
    # footholds: left stance at 0, then alternate, advancing L_S/2 per step
    p = [np.array([0.0, a])] + [np.array([0.33 + 0.33 * (k - 1), a * (-1) ** k]) for k in range(1, n)]
    Ts = [T0] + [T] * (n - 1)
    zE = [None] * n
    zE[-1] = p[-1]
    for k in range(n - 2, -1, -1):
        zE[k] = p[k + 1] + np.exp(-w * Ts[k + 1]) * (zE[k + 1] - p[k + 1])
    assert np.allclose(np.array(zE[:10]), fs.zeta_E[:10], atol=1e-12)
    # steady state in closed form: zeta_E - p_next = (s/(E-1), d/(E+1))
    E = np.exp(w * T)
    assert zE[5][0] - p[6][0] == pytest.approx(0.33 / (E - 1), rel=1e-9)
    assert zE[5][1] - p[6][1] == pytest.approx((p[7][1] - p[6][1]) / (E + 1), rel=1e-9)
    # each step's ZMP by eq. 9 with zeta_d = zeta_E over the step time is mid-foot
    for k in range(1, 10):
        b = np.exp(w * Ts[k])
        pk = (zE[k] - b * zE[k - 1]) / (1 - b)
        assert np.allclose(pk, p[k], atol=1e-9)
    # the planned DCM outside the windows equals eq. 8 through these targets
    t_starts = [cfg.gait.weight_shift + T0 + T * (k - 1) for k in range(1, 8)]
    tau = np.concatenate([np.linspace(ts + 0.2, ts + T - 0.2, 7) for ts in t_starts])
    k = np.array([int((tt - cfg.gait.weight_shift - T0) // T) + 1 for tt in tau])
    t_end = cfg.gait.weight_shift + T0 + T * k
    mine = np.array([p[kk] + np.exp(w * (tt - te)) * (zE[kk] - p[kk]) for kk, tt, te in zip(k, tau, t_end)])
    assert np.allclose(plan.reference.evaluate(tau)["zeta"], mine, atol=1e-11)


def _inside(pts, corners, tol=1e-9):
    hull = ConvexHull(corners)
    return np.all(pts @ hull.equations[:, :2].T + hull.equations[:, 2] <= tol, axis=1)


def _rect(c, fl, fw):
    return np.array([[c[0] + sx * fl / 2, c[1] + sy * fw / 2] for sx in (-1, 1) for sy in (-1, 1)])


def test_zmp_inside_support_polygon(plan):
    """Single support: the stance foot (0.275 x 0.125 m); double support: the hull of both."""
    S = plan.signals
    g = plan.meta["geometry"]
    fl, fw = g["foot_length"], g["foot_width"]
    zmp = plan.xy("zmp")
    sup = S["support"]
    la, ra = plan.xyz("lankle"), plan.xyz("rankle")
    on_ground_l = np.isclose(la[:, 2], g["ankle_height"])
    on_ground_r = np.isclose(ra[:, 2], g["ankle_height"])
    assert np.all(on_ground_l[sup >= 0]) and np.all(on_ground_r[sup <= 0])
    step = 7  # every 7th sample, all phases
    bad = 0
    for i in range(0, len(zmp), step):
        if sup[i] > 0:
            ok = _inside(zmp[i:i + 1], _rect(la[i], fl, fw))
        elif sup[i] < 0:
            ok = _inside(zmp[i:i + 1], _rect(ra[i], fl, fw))
        else:
            ok = _inside(zmp[i:i + 1], np.vstack([_rect(la[i], fl, fw), _rect(ra[i], fl, fw)]))
        bad += int(not ok[0])
    assert bad == 0
    # mid-foot in single support, exactly
    single = sup != 0
    foot = np.where((sup > 0)[:, None], la[:, :2], ra[:, :2])
    assert np.abs(zmp[single] - foot[single]).max() < 1e-9


def test_footholds_advance_half_stride(plan):
    p = plan.footsteps.p
    assert np.allclose(np.diff(p[:10, 0]), 0.33)
    assert np.allclose(np.abs(np.diff(p[:10, 1])), 0.2)
