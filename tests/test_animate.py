"""``exowalk animate`` / ``exowalk view``: frame count, frame 0's ankles where the plan puts them
(in 3-D and through the camera projection the stick figure draws), ground-force arrows from a
ground log, and the one-line errors."""

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from exowalk.analysis.animation import (
    StickFigure,
    animate,
    build_scene,
    frame_times,
    project,
)
from exowalk.cli import main
from exowalk.config import ExowalkConfig
from exowalk.planning import plan_gait, write_plan

ANKLES = ["lankle_x", "lankle_y", "lankle_z", "rankle_x", "rankle_y", "rankle_z"]


def cli(*args):
    with pytest.raises(SystemExit) as e:
        main([str(a) for a in args])
    return e.value.code


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    write_plan(plan_gait(ExowalkConfig()), d)
    return d


def test_frame_count_and_frame0_ankles_are_the_plans(plan_dir, tmp_path):
    out = tmp_path / "walk.gif"
    assert cli("animate", plan_dir, "--out", out, "--fps", 4, "--start", 4.7, "--end", 6.6,
               "--renderer", "matplotlib", "--size", "160x120") == 0
    with Image.open(out) as im:
        assert im.n_frames == len(frame_times(4.7, 6.6, 4, 1.0)) == 8 and im.size == (160, 120)
    s = build_scene(plan_dir, fps=4, start=4.7, end=6.6)
    plan = pd.read_csv(plan_dir / "plan.csv")
    want = plan[ANKLES].to_numpy()[s.rows[0]].reshape(2, 3)
    assert s.t[0] == pytest.approx(4.7) and want[0, 2] > 0.12  # the left foot swings: off the ground
    assert np.allclose(s.ankles[0], want, atol=1e-6)  # forward kinematics of the model = the plan's IK
    fig = StickFigure(s, 160, 120)
    fig.draw(0)
    for i, side in enumerate(("left", "right")):
        line = fig.legs[side]
        drawn = np.array([line.get_xdata()[-1], line.get_ydata()[-1]])
        assert np.allclose(drawn, project(want[i]), atol=1e-6)


def test_speed_and_fps_set_the_frames_of_a_ground_log(plan_dir, tmp_path):
    """A log folder with the ground plant's columns: pelvis from the log, COP as ZMP, GRF arrows."""
    tr, pl = pd.read_csv(plan_dir / "trajectory.csv"), pd.read_csv(plan_dir / "plan.csv")
    n = 1500
    cols = {"t": tr.t[:n]} | {c: tr[c][:n] for c in tr.columns if c.startswith("q_")}
    cols |= {c: pl[c][:n] for c in ("pelvis_x", "pelvis_y", "pelvis_z")}
    cols |= {"grf_l_z": np.full(n, 300.0), "grf_r_z": np.linspace(0, 500, n),
             "cop_x": pl.zmp_x[:n], "cop_y": pl.zmp_y[:n]}
    log = tmp_path / "run"
    log.mkdir()
    pd.DataFrame(cols).to_csv(log / "log.csv", index=False)
    res = animate(log, tmp_path / "g.gif", fps=10, speed=2.0, renderer="matplotlib", width=120, height=90)
    assert res["frames"] == len(frame_times(0.0, tr.t[n - 1], 10, 2.0)) == 8
    s = res["scene"]
    assert np.allclose(s.ankles[0], pl[ANKLES].to_numpy()[0].reshape(2, 3), atol=1e-6)
    assert np.allclose(s.grf[:, 0, 2], 300.0) and np.allclose(s.grf[:, 1, :2], 0.0)
    assert np.allclose(s.zmp[:, :2], pl[["zmp_x", "zmp_y"]].to_numpy()[s.rows])
    a = StickFigure(s, 120, 90).artists(3)["grf_0"]
    assert np.allclose(a[1] - a[0], project(np.array([0, 0, 0.3])))  # 300 N = 0.3 m, straight up


def test_mujoco_renderer_where_it_starts(plan_dir, tmp_path):
    from exowalk.analysis.animation import MujocoView

    s = build_scene(plan_dir, fps=2, start=3.0, end=4.0)
    try:
        view = MujocoView(s, ExowalkConfig(), 96, 64)
    except Exception as err:  # noqa: BLE001
        pytest.skip(f"no offscreen OpenGL here: {err}")
    try:
        frames = [view.draw(k) for k in range(len(s.t))]
    finally:
        view.close()
    assert len(frames) == 3 and frames[0].shape == (64, 96, 3) and frames[0].std() > 1


def test_bad_inputs_are_one_line_exit_2(plan_dir, tmp_path, capsys, monkeypatch):
    assert cli("animate", tmp_path, "--out", tmp_path / "x.gif") == 2
    assert "holds neither" in capsys.readouterr().err
    assert cli("animate", plan_dir, "--out", tmp_path / "x.avi") == 2
    assert ".gif or .mp4" in capsys.readouterr().err
    monkeypatch.setattr("shutil.which", lambda name: None)
    assert cli("animate", plan_dir, "--out", tmp_path / "x.mp4") == 2
    assert "ffmpeg" in capsys.readouterr().err
    assert cli("animate", plan_dir, "--out", tmp_path / "x.gif", "--fps", 0) == 2
    assert cli("animate", plan_dir, "--out", tmp_path / "x.gif", "--size", "big") == 2
    capsys.readouterr()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert cli("view", plan_dir) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no display" in err


def test_report_section_animates_one_planned_cycle(plan_dir):
    import json

    from exowalk.analysis.animation import animation_section

    sec = animation_section(plan_dir)
    (fig,) = sec.figures
    meta = json.loads((plan_dir / "plan.json").read_text())
    t0 = meta["periodic_start_s"]
    with Image.open(plan_dir / fig.path) as im:
        assert im.n_frames == len(frame_times(t0, t0 + meta["period_s"], 8.0, 2.0))


def test_view_on_a_display_that_does_not_open_is_one_line_exit_2(plan_dir):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"} | {"DISPLAY": "nowhere.invalid:7"}
    r = subprocess.run([sys.executable, "-m", "exowalk", "view", str(plan_dir)], env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot open a window" in r.stderr, r.stderr
