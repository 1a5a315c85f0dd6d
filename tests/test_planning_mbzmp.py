"""The multibody ZMP correction (planning/mbzmp.py): on the ground the full model's ZMP keeps at
least 20 mm inside the stance foot everywhere, checked by the independent path of
model.multibody (finite differences of plan.csv's pelvis) and analysis' support polygons; the
planner's identities still hold on the corrected plan (the COM of eq. 6 is unchanged, the pelvis
carries the offset); random feasible gaits keep the margin."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from exowalk.config import config_from_dict
from exowalk.joints import JOINTS
from exowalk.model.drive import drive_params
from exowalk.model.multibody import multibody_zmp
from exowalk.planning import ik, mbzmp, plan_gait

GROUND = {"plant": {"condition": "ground"}}


@pytest.fixture(scope="module", params=["paper", "human"])
def cfg(request):
    """The ground plan of either height (gait.height; "human" is the ground default)."""
    return config_from_dict({**GROUND, "gait": {"height": request.param}})


@pytest.fixture(scope="module")
def plan(cfg):
    return plan_gait(cfg)


def _single_support_margin(cfg, plan, every=0.01):
    """The check's margin in single support, from model.multibody and analysis.figures_zmp."""
    from exowalk.analysis.figures_zmp import support_margin

    r = multibody_zmp(cfg, plan, every=every)
    m = support_margin(r["t"], np.column_stack([r["zmp_mb_x"], r["zmp_mb_y"]]), plan.meta)
    single = (r["support"] != 0) & np.isfinite(m)
    return m[single].min(), m[np.isfinite(m)].min()


def test_ground_default_keeps_20mm_in_single_support(cfg, plan):
    z = plan.meta["multibody_zmp"]
    assert z["corrected"] and plan.meta["multibody_zmp_margin_mm"] >= 20.0
    assert plan.meta["multibody_zmp_margin_mm"] > z["margin_uncorrected_mm"] + 20.0  # what the correction adds
    single, every = _single_support_margin(cfg, plan, 0.002)
    assert single >= 0.020
    # the planner's own coarse check (10 ms) agrees with the independent one (2 ms), to what a
    # sharp minimum between its samples hides: with the human height's ZMP held under the ankle
    # (height.SAGITTAL_BAND) the least margin, 33.5 mm, lasts a few ms after the initial step's
    # lift-off (t = 3.396 s), where the coarse grid reads 37.1 mm at its least
    assert every * 1e3 == pytest.approx(plan.meta["multibody_zmp_margin_mm"], abs=4.0)


def test_suspended_default_is_uncorrected_and_reports_its_margin():
    p = plan_gait(config_from_dict({}))
    assert np.array_equal(p.signals["pelvis_x"], p.signals["com_x"])
    assert np.array_equal(p.signals["pelvis_y"], p.signals["com_y"])
    z = p.meta["multibody_zmp"]
    assert not z["corrected"] and z["iterations"] == 0
    assert p.meta["multibody_zmp_margin_mm"] == z["margin_uncorrected_mm"] < 0.0


def test_identities_on_the_corrected_plan(cfg, plan):
    """The DCM signals of plan.csv are the uncorrected planner's (same timing); the pelvis
    carries the offset; the hips sit beside it; the IK puts the ankles where the planner did."""
    g = plan.meta["drive_limits"]["gait"]
    same = config_from_dict({**GROUND, "gait": {
        "enforce_drive_limits": False, "multibody_zmp_correction": False, "height": cfg.gait.height,
        "landing_speed": plan.meta["landing"]["speed_mps"],  # the human height lands slower (retimed)
        "initial_step": {"T_S": g["initial_step_T_S"], "L_S": 0.33,
                         "t_X": g["initial_step_T_S"] / 1.4, "t_Z": g["initial_step_T_S"] / 1.5}}})
    u = plan_gait(same)
    assert u.meta["multibody_zmp"]["margin_uncorrected_mm"] == pytest.approx(
        plan.meta["multibody_zmp"]["margin_uncorrected_mm"], abs=1e-9)
    for c in ("com_x", "com_y", "dcm_x", "dcm_y", "dcm_ref_x", "zmp_x", "zmp_y", "lankle_x", "rankle_z"):
        assert np.allclose(plan.signals[c], u.signals[c], atol=1e-12), c
    off = plan.xy("pelvis") - plan.xy("com")
    assert 0.005 < np.abs(off).max() < 0.1
    a = 0.5 * cfg.body.hip_spacing
    s = plan.signals
    assert np.allclose(s["lhip_y"], s["pelvis_y"] + a) and np.allclose(s["rhip_y"], s["pelvis_y"] - a)
    assert np.array_equal(s["lhip_x"], s["pelvis_x"])
    q = plan.trajectory.q
    for side, key in ((1, "l"), (-1, "r")):
        cols = [JOINTS.index(key + j) for j in ("hr", "hp", "kp")]
        r = ik.leg_fk(q[:, cols[0]], q[:, cols[1]], q[:, cols[2]], side, cfg.body.thigh_length,
                      cfg.body.shank_length)
        assert np.abs(plan.xyz(key + "hip") + r - plan.xyz(key + "ankle")).max() < 1e-9
    # the walk starts from the uncorrected standing pose at rest
    assert np.abs(off[0]).max() < 1e-9
    assert np.allclose(plan.trajectory.q[0], u.trajectory.q[0], atol=1e-9)
    assert np.abs(plan.trajectory.dq[0]).max() < 1e-6


def test_corrected_plan_tiles_like_the_direct_one(cfg, plan):
    d = plan_gait(cfg, tile=False)
    assert np.abs(d.trajectory.q - plan.trajectory.q).max() < 1e-7
    assert np.abs(d.xy("pelvis") - plan.xy("pelvis")).max() < 1e-8
    tr = plan.trajectory
    n, s = int(round(tr.period / tr.dt)), int(round(tr.periodic_start / tr.dt))
    assert np.allclose(tr.q[s + n:s + 2 * n], tr.q[s:s + n], atol=1e-12)
    # no seam where the start joins the cycle or one cycle the next: the second difference
    # there is the planned acceleration, to the truncation error of the samples around it (the
    # human height's short double support puts the end of the landing's press at the seam,
    # where the central difference is 0.03-0.05 rad/s^2 off on every sample)
    d2 = (tr.q[2:] - 2 * tr.q[1:-1] + tr.q[:-2]) / tr.dt**2
    err = np.abs(d2 - tr.ddq[1:-1]).max(axis=1)
    for k in (s, s + n):
        local = max(err[k - 1 - 6:k - 1 - 1].max(), err[k - 1 + 2:k - 1 + 7].max())
        assert err[k - 1] < 5e-3 + 2.0 * local, k


def test_offset_is_periodic_and_joins_the_start_smoothly():
    S, P = 3.3, 5.2
    grid = mbzmp.coarse_grid(S, P)
    rng = np.random.default_rng(0)
    e = 0.01 * rng.normal(size=(len(grid.t), 2))
    ys, yc, _ = mbzmp.smoother_update(e, grid, 3.3, np.array([0.77, 0.77]), ramp=2.0)
    off = mbzmp.offset_from_nodes(grid, ys, yc)
    o, od, _ = off(np.array([S - 1e-9, S + 1e-9, S + P - 1e-9]))
    assert np.allclose(o[0], o[1], atol=1e-8) and np.allclose(od[0], od[1], atol=1e-6)
    assert np.allclose(o[1], o[2], atol=1e-8)
    o0, od0, _ = off(np.array([0.0]))
    assert np.abs(o0).max() < 1e-12 and np.abs(od0).max() < 1e-12
    # the mirror: half a cycle later x is the same, y opposite
    t = S + np.linspace(0.0, P / 2, 7)
    a, _, _ = off(t)
    b, _, _ = off(t + P / 2)
    assert np.allclose(b, a * mbzmp.MIRROR, atol=1e-9)


def test_smoother_inverts_the_cart_table():
    """On the cycle the update y solves y - y''/w^2 = -e/alpha: for e = cos, y is cos / (1 + (W/w)^2)."""
    S, P, w = 2.0, 4.0, 3.0
    grid = mbzmp.coarse_grid(S, P)
    W = 2 * np.pi / P
    t = grid.t
    e = np.column_stack([np.cos(W * (t - S)), np.zeros_like(t)])
    # the mirror symmetry keeps the x part of a function with f(t + P/2) = f(t): use 2W
    e = np.column_stack([np.cos(2 * W * (t - S)), np.zeros_like(t)])
    _, yc, _ = mbzmp.smoother_update(e, grid, w, np.array([0.5, 0.5]))
    want = -2.0 * np.cos(2 * W * (t[grid.m1:] - S)) / (1 + (2 * W / w) ** 2)
    assert np.allclose(yc[:, 0], want, atol=2e-4)


@given(T_S=st.floats(1.1, 1.5), L_S=st.floats(0.45, 0.68), stretch=st.floats(1.8, 2.5),
       h_f=st.floats(0.03, 0.06))
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_feasible_gaits_keep_the_margin(T_S, L_S, stretch, h_f):
    T_S, L_S, stretch, h_f = round(T_S, 2), round(L_S, 2), round(stretch, 1), round(h_f, 3)
    cfg = config_from_dict({**GROUND, "gait": {
        "stretch": stretch, "duration": 45.0,  # room for the extra cycles a retimed start may need
        "step": {"T_S": T_S, "L_S": L_S, "h_f": h_f},
        "initial_step": {"T_S": T_S / 2, "L_S": L_S / 2, "h_f": h_f}}})
    p = plan_gait(cfg)
    assert p.meta["multibody_zmp"]["margin_single_support_mm"] >= 20.0
    assert np.abs(p.trajectory.dq).max() <= drive_params(cfg.plant.drive).speed_limit
    single, _ = _single_support_margin(cfg, p)
    assert single >= 0.018  # the independent check on plan.csv, 10 ms samples


def test_plan_json_has_the_margin_in_both_settings(tmp_path):
    import json

    from exowalk.planning import write_plan

    for d in ({}, GROUND):
        p = plan_gait(config_from_dict(d))
        write_plan(p, tmp_path)
        meta = json.loads((tmp_path / "plan.json").read_text())
        assert isinstance(meta["multibody_zmp_margin_mm"], float)
        notes = meta["drive_limits"]["retimed"]
        if d == GROUND:  # the human height's plan (the ground default) needs no retiming
            assert notes == [] and meta["height"]["mode"] == "human"
        else:
            assert notes[0]["parameter"] == "gait.initial_step.T_S"
        df = pd.read_csv(tmp_path / "plan.csv")
        assert {"pelvis_x", "pelvis_y", "com_x", "dcm_x"} <= set(df.columns)
