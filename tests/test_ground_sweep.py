"""What the walk on the ground takes (analysis/ground_targets.py, sweep/ground.py,
``exowalk ground-sweep``): the targets' thresholds, the least point that meets each, the
pairing with PD, and the command end to end."""

import math
import subprocess
import sys

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.analysis.ground_targets import HEEL, HIP_ROLL, SHARE, STEP, TARGET_NAMES, judge, what_it_takes
from exowalk.joints import JOINTS
from exowalk.sweep.ground import drive_limits, grid, judge_rows, point_data


def _m(fell=False, cm=0.05, cp=0.2, cop=0.995, lim=0.0, spd=2.0, vlim=3.0, rmse=1.0):
    g = {"fell": fell, "fall_time_s": 7.0 if fell else None, "crutch_load_mean_bw": cm, "crutch_load_peak_bw": cp,
         "cop_inside_share": cop, "at_limit_share": lim, "peak_speed_rad_s": {"lkp": spd, "lhp": spd / 2},
         "speed_limit_rad_s": vlim}
    return {"ground": g, "joints": {j: {"rmse_deg": rmse} for j in JOINTS}}


def test_each_target_at_its_threshold():
    assert all(v for k, v in judge(_m()).items() if k != "vs_pd") and judge(_m())["vs_pd"] is None
    assert judge(_m(cm=0.10, cp=0.25))["crutch_load"]  # "at most"
    assert not judge(_m(cm=0.1001))["crutch_load"] and not judge(_m(cp=0.2501))["crutch_load"]
    assert judge(_m(cop=0.99))["cop_inside"] and not judge(_m(cop=0.9899))["cop_inside"]
    assert not judge(_m(lim=0.01))["at_limit"] and judge(_m(lim=0.0099))["at_limit"]  # "under 1 %"
    assert judge(_m(spd=3.0))["peak_speed"] and not judge(_m(spd=3.0001))["peak_speed"]
    assert not judge(_m(fell=True))["no_fall"]
    pd_ = _m(rmse=3.0)
    assert judge(_m(rmse=1.0), pd_)["vs_pd"] and not judge(_m(rmse=1.0001), pd_)["vs_pd"]
    assert judge(_m(rmse=0.1), _m(fell=True, rmse=3.0))["vs_pd"] is None  # spans differ: not judged
    assert judge(_m(fell=True, rmse=0.1), pd_)["vs_pd"] is None


def _row(share, step, ctl, fell=False, cm=0.05, lim=0.0, rmse=1.0):
    return {"point": f"{share} {step}", SHARE: share, STEP: step, "controller": ctl, "status": "ok", "fell": fell,
            "fall_time_s": 5.0 if fell else None, "crutch_load_mean_bw": cm, "crutch_load_peak_bw": 0.2,
            "cop_inside_share": 0.995, "at_limit_share": lim, "speed_limit_rad_s": 3.0, "peak_speed_rad_s": 2.0,
            "peak_speed_joint": "lkp", "pitch_rmse_deg": rmse}


def test_judge_rows_pairs_with_pd_and_a_fall_meets_nothing_else():
    rows = [_row(0.0, 0.66, "pd", rmse=9.0), _row(0.0, 0.66, "arc", rmse=2.0),
            _row(0.3, 0.66, "pd", fell=True, rmse=20.0), _row(0.3, 0.66, "arc", rmse=1.0)]
    judge_rows(rows)
    assert rows[1]["pitch_vs_pd"] == pytest.approx(2.0 / 9.0) and rows[1]["met_vs_pd"] is True
    assert rows[0]["met_vs_pd"] is None  # PD is not compared with itself
    assert math.isnan(rows[3].get("pitch_vs_pd", math.nan)) and rows[3]["met_vs_pd"] is None  # PD fell there
    assert rows[2]["met_no_fall"] is False
    assert all(rows[2]["met_" + t] is False for t in TARGET_NAMES if t not in ("no_fall", "vs_pd"))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0.0, 0.3, 0.5, 0.7]), st.sampled_from([0.4, 0.5, 0.66]),
                          st.booleans(), st.floats(0.0, 0.05)), min_size=1, max_size=12,
                unique_by=lambda p: (p[0], p[1])))  # a point walked twice is two seeds (merge_seeds)
def test_what_it_takes_is_the_least_point_that_meets(points):
    rows = [_row(s, L, "arc", fell=f, lim=lim) for s, L, f, lim in points]
    judge_rows(rows)
    out = {r["target"]: r for r in what_it_takes(rows)}
    for t in ("no_fall", "at_limit"):
        ok = [r for r in rows if r["met_" + t]]
        res = out[t]
        assert res["met"] is bool(ok) and res["points"] == len(rows)
        if ok:
            least = min(ok, key=lambda r: (r[SHARE], -r[STEP]))
            assert res["point"] == f"support {100 * least[SHARE]:.0f} %, L_S {least[STEP]:g} m"
        else:  # the best point is one of the sweep's
            assert res["point"] in {f"support {100 * r[SHARE]:.0f} %, L_S {r[STEP]:g} m" for r in rows}


def test_point_data_sets_the_initial_step_to_half_the_stride():
    from exowalk.config import ExowalkConfig, config_from_dict
    from exowalk.sweep.grid import config_data

    base = config_data(ExowalkConfig())
    c = config_from_dict(point_data(base, {SHARE: 0.3, STEP: 0.4}))
    assert c.gait.step.L_S == 0.4 and c.gait.initial_step.L_S == pytest.approx(0.2)
    assert c.plant.ground.crutch.weight_support == 0.3
    assert base["gait"]["step"]["L_S"] == 0.66  # the base is not touched


def test_the_hip_roll_axis_sets_both_hip_roll_drives_and_nothing_else():
    from exowalk.config import ExowalkConfig, config_from_dict
    from exowalk.model.drive import drive_params
    from exowalk.sweep.grid import config_data

    pts = grid((0.0, 0.3), (0.4,), (61.7, 92.6))
    assert [(p[SHARE], p[HIP_ROLL]) for p in pts] == [(0.0, 61.7), (0.3, 61.7), (0.0, 92.6), (0.3, 92.6)]
    assert all(HIP_ROLL not in p for p in grid((0.0,), (0.4,)))
    base = config_data(ExowalkConfig())
    before = drive_limits(base)
    lim = drive_params(config_from_dict(point_data(base, {SHARE: 0.0, STEP: 0.4, HIP_ROLL: 92.6})).plant.drive)
    for c, j in enumerate(JOINTS):
        assert lim.torque_limit[c] == (92.6 if j in ("lhr", "rhr") else pytest.approx(before[c]))
    assert drive_limits(base) == before  # the base is not touched


def test_what_it_takes_prefers_the_weaker_hip_roll_drive_at_equal_support():
    rows = [{**_row(0.0, 0.4, "arc"), HIP_ROLL: 123.4, "point": "a"},
            {**_row(0.0, 0.3, "arc"), HIP_ROLL: 92.6, "point": "b"},
            {**_row(0.0, 0.66, "arc", lim=0.5), HIP_ROLL: 61.7, "point": "c"}]
    judge_rows(rows)
    res = {r["target"]: r for r in what_it_takes(rows)}["at_limit"]
    assert res["met"] is True and res["point"] == "support 0 %, L_S 0.3 m, hip roll drive 92.6 N m"
    one = {r["target"]: r for r in what_it_takes(rows[:1])}["at_limit"]  # one drive: not named
    assert one["point"] == "support 0 %, L_S 0.4 m"


def test_the_heel_lift_axis_is_a_gait_path_and_the_least_lift_is_preferred():
    from exowalk.config import ExowalkConfig, config_from_dict
    from exowalk.sweep.grid import config_data

    pts = grid((0.0,), (0.4,), None, (0.0, 0.05))
    assert [p[HEEL] for p in pts] == [0.0, 0.05] and all(HIP_ROLL not in p for p in pts)
    assert len(grid((0.0, 0.3), (0.4, 0.3), (61.7, 92.6), (0.0, 0.05))) == 16
    c = config_from_dict(point_data(config_data(ExowalkConfig()), pts[1]))
    assert c.gait.heel_lift == 0.05
    rows = [{**_row(0.6, 0.4, "arc"), HEEL: 0.05, "point": "a"},
            {**_row(0.6, 0.4, "arc", lim=0.5), HEEL: 0.0, "point": "b"},
            {**_row(0.6, 0.3, "arc"), HEEL: 0.0, "point": "c"}]
    judge_rows(rows)
    res = {r["target"]: r for r in what_it_takes(rows)}["at_limit"]
    assert res["point"] == "support 60 %, L_S 0.3 m, heel lift 0 m"  # no lift beats a longer stride


@pytest.mark.slow
def test_ground_sweep_command_end_to_end(tmp_path):
    out = tmp_path / "gs"
    r = subprocess.run([sys.executable, "-m", "exowalk", "ground-sweep", "--out", str(out), "--support", "0,0.6",
                        "--step", "0.4", "--duration", "2", "--workers", "1"],
                       capture_output=True, text=True, env={"MPLBACKEND": "Agg", **__import__("os").environ})
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out / "ground_sweep.csv")
    assert len(df) == 4 and set(df["controller"]) == {"pd", "arc"} and (df["status"] == "ok").all()
    assert set(df[SHARE]) == {0.0, 0.6} and set(df[STEP]) == {0.4}
    # the constant support is in the crutch load: at 60 % the mean load is at least 60 % of W
    # the constant 60 % is in the load; the spring adds to it, or takes a little where the wearer's own
    # push lifts the pelvis above its path (0.598 measured with the healthy wearer)
    assert (df.loc[df[SHARE] == 0.6, "crutch_load_mean_bw"] >= 0.6 - 0.03).all()
    takes = pd.read_csv(out / "what_it_takes.csv")
    assert set(takes["controller"]) == {"pd", "arc"}
    assert set(takes.loc[takes["controller"] == "arc", "target"]) == set(TARGET_NAMES)
    assert "What the walk on the ground takes" in r.stdout
    assert (out / "ground_sweep.png").stat().st_size > 10_000
    # each named point's configuration, to walk it again: the support and stride of that point
    from exowalk.config import load_config

    for t in takes.to_dict("records"):
        if t["point"] == "-":
            continue
        c = load_config(out / t["config"])
        assert t["point"].startswith(f"support {100 * c.plant.ground.crutch.weight_support:.0f} %, "
                                     f"L_S {c.gait.step.L_S:g} m")
        assert c.plant.condition == "ground" and c.gait.initial_step.L_S == pytest.approx(c.gait.step.L_S / 2)


@pytest.mark.parametrize("args, field", [(["--support", "2"], "--support"), (["--step", "x"], "--step"),
                                         (["--controllers", "nope"], "--controllers"),
                                         (["--hip-roll-torque", "0"], "--hip-roll-torque"),
                                         (["--hip-roll-torque", "2y"], "--hip-roll-torque"),
                                         (["--heel-lift", "0.5"], "--heel-lift"),
                                         (["--seeds", "0,x"], "--seeds"), (["--seeds", "0", "--seed", "1"], "--seeds")])
def test_ground_sweep_bad_arguments_are_one_line_exit_2(tmp_path, args, field):
    r = subprocess.run([sys.executable, "-m", "exowalk", "ground-sweep", "--out", str(tmp_path / "x"), *args],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().startswith(f"exowalk: error: {field}")
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()  # nothing is created before the arguments are checked


def test_extra_points_are_listed_but_not_what_it_takes():
    """A rule point (another crutch spring) that meets a target does not answer for the grid."""
    rows = [_row(0.0, 0.66, "arc", cm=0.2), {**_row(0.0, 0.66, "arc", cm=0.05), "grid": False, "point": "soft"}]
    judge_rows(rows)
    assert rows[1]["met_crutch_load"] is True
    res = {r["target"]: r for r in what_it_takes(rows)}["crutch_load"]
    assert res["met"] is False and res["points"] == 1


def test_a_point_that_cannot_be_planned_is_a_row_and_exit_1(tmp_path):
    out = tmp_path / "gs"
    r = subprocess.run([sys.executable, "-m", "exowalk", "ground-sweep", "--out", str(out), "--support", "0",
                        "--step", "1.8", "--duration", "1", "--controllers", "arc", "--workers", "1"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    df = pd.read_csv(out / "ground_sweep.csv")
    err = df["error"][0]  # out of reach (paper height) or beyond the drive however retimed (human height)
    assert list(df["status"]) == ["error"] and ("gait.step.L_S" in err or "plant.drive" in err), err
    takes = pd.read_csv(out / "what_it_takes.csv")
    assert len(takes) == 0
    assert list(takes.columns) == ["controller", "target", "met", "point", "value", "points", "config"]


def test_hip_roll_torques_read_as_newtons_or_as_multiples_of_the_drive():
    from exowalk.config import ExowalkConfig
    from exowalk.model.drive import drive_params
    from exowalk.studies.sweeps import hip_rolls as _hip_rolls

    cfg = ExowalkConfig()
    base = float(drive_params(cfg.plant.drive).torque_limit[JOINTS.index("lhr")])
    assert _hip_rolls("1x, 1.5X,92.6", cfg) == (base, 1.5 * base, 92.6)
    assert _hip_rolls(None, cfg) is None


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.3), st.floats(0.0, 0.05), st.booleans()), min_size=2, max_size=5))
def test_on_several_seeds_a_point_meets_a_target_only_on_every_seed(walks):
    """The worst seed decides: the largest crutch load and at-limit share, a fall if any fell."""
    from exowalk.analysis.ground_targets import merge_seeds

    rows = [{**_row(0.0, 0.4, "arc", fell=f, cm=cm, lim=lim), "seed": k} for k, (cm, lim, f) in enumerate(walks)]
    judge_rows(rows)
    (m,) = merge_seeds(rows)
    assert m["seeds"] == len(walks) and m["fell"] is any(f for _, _, f in walks)
    assert m["crutch_load_mean_bw"] == max(cm for cm, _, _ in walks)
    assert m["at_limit_share"] == max(lim for _, lim, _ in walks)
    for t in ("no_fall", "crutch_load", "at_limit"):
        assert m["met_" + t] is all(r["met_" + t] for r in rows)
    res = {r["target"]: r for r in what_it_takes(rows)}["crutch_load"]
    assert res["met"] is m["met_crutch_load"] and res["points"] == 1
    assert res["value"].endswith(f"(worst of {len(walks)} seeds)")


def test_judge_rows_pairs_each_seed_with_pds_walk_on_that_seed():
    rows = [{**_row(0.0, 0.66, "pd", rmse=9.0), "seed": 0}, {**_row(0.0, 0.66, "pd", rmse=3.0), "seed": 1},
            {**_row(0.0, 0.66, "arc", rmse=2.0), "seed": 0}, {**_row(0.0, 0.66, "arc", rmse=2.0), "seed": 1}]
    judge_rows(rows)
    assert rows[2]["pitch_vs_pd"] == pytest.approx(2 / 9) and rows[3]["pitch_vs_pd"] == pytest.approx(2 / 3)
    assert rows[2]["met_vs_pd"] is True and rows[3]["met_vs_pd"] is False


def test_the_reports_notes_name_what_no_point_met_and_the_least_crutch_load(tmp_path):
    from exowalk.analysis.figures_ground import takes_notes
    from exowalk.analysis.ground_targets import point_text
    from exowalk.sweep.ground import TAKES_COLUMNS

    rows = [_row(0.0, 0.4, "pd", cm=0.7), _row(0.3, 0.4, "pd", cm=0.55), _row(0.6, 0.4, "pd", fell=True, cm=0.2),
            _row(0.0, 0.4, "arc", rmse=0.2), _row(0.3, 0.4, "arc", lim=0.5, rmse=0.2)]
    for r in rows:
        r["grid"] = True
        r.update(crutch_moment_rms_nm=40.0, crutch_load_with_moment_mean_bw=0.2, crutch_load_with_moment_peak_bw=0.5,
                 point=point_text(r))  # the sweep's own labels
    judge_rows(rows)
    pd.DataFrame(rows).to_csv(tmp_path / "s.csv", index=False)
    pd.DataFrame(what_it_takes(rows), columns=list(TAKES_COLUMNS)).to_csv(tmp_path / "t.csv", index=False)
    pd_note, arc_note = takes_notes(tmp_path / "t.csv", tmp_path / "s.csv")
    assert pd_note.startswith("At no point of the sweep does pd meet: crutch load")
    assert "at least 55.0 % of the weight" in pd_note  # the fall's 20 % does not count
    assert "all of them at once at support 0 %, L_S 0.4 m." in arc_note
    # where the crutch load is met, the same walk with the spring's moment counted as shoulder force
    assert arc_note.endswith("(40 N m RMS) as the force at the shoulders that makes it gives 20.0 % / 50.0 %: "
                             "not met by that stricter measure.")
