"""``exowalk sweep`` end to end: files, table, figure; one-line errors with exit status 2."""

import importlib.util
import json

import pandas as pd
import pytest

from exowalk.cli import main
from exowalk.joints import JOINTS

HAS_RAY = importlib.util.find_spec("ray") is not None


def _exit(args):
    with pytest.raises(SystemExit) as e:
        main(args)
    return e.value.code


def test_cli_sweep_writes_csv_json_figure_and_table(tmp_path, capsys):
    out = tmp_path / "s"
    code = _exit(["sweep", "--param", "control.pd.K_cp=150,250", "--controllers", "pd", "--duration", "1",
                  "--backend", "serial", "--out", str(out)])
    assert code == 0
    cap = capsys.readouterr()
    assert "mean RMSE" in cap.out and "2 jobs ok, 0 failed" in cap.out
    df = pd.read_csv(out / "sweep.csv")
    assert list(df.columns[:2]) == ["job", "control.pd.K_cp"]
    assert len(df) == 2 * (len(JOINTS) + 1) and set(df["joint"]) == {*JOINTS, "mean"}
    assert (df["status"] == "ok").all() and df["rmse_deg"].notna().all()
    # the stiffer PD tracks better, joint by joint
    piv = df.pivot(index="joint", columns="control.pd.K_cp", values="rmse_deg")
    assert (piv[250] < piv[150]).all()
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["grid"] == [{"path": "control.pd.K_cp", "values": ["150", "250"]}]
    assert meta["controllers"] == ["pd"] and meta["duration_s"] == 1.0 and meta["status"] == "complete"
    assert meta["command"] == ["exowalk", "sweep", "--param", "control.pd.K_cp=150,250", "--controllers", "pd",
                               "--duration", "1.0", "--backend", "serial", "--out", str(out)]
    assert meta["versions"]["mujoco"] and meta["config"]["control"]["pd"]["K_cp"]
    assert (out / "sweep.png").stat().st_size > 0
    # resume: nothing left to do, the same file
    before = (out / "sweep.csv").read_text()
    assert _exit(["sweep", "--param", "control.pd.K_cp=150,250", "--controllers", "pd", "--duration", "1",
                  "--backend", "serial", "--resume", "--no-figures", "--out", str(out)]) == 0
    assert "2 already done" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == before


@pytest.mark.parametrize("args, words", [
    (["--param", "control.arc.Gama=1,2"], "--param control.arc.Gama: unknown parameter 'Gama'"),
    (["--param", "control.pd.K_cp=[1,2,3]"], "--param control.pd.K_cp=[1,2,3]: K_cp needs 6 values"),
    (["--param", "control.pd.K_cp=100,-5"], "--param control.pd.K_cp=-5: each value must be a positive"),
    (["--param", "gait.stretch=abc"], "--param gait.stretch=abc:"),
    (["--param", "gait.stretch=1", "--controllers", "pd,nope"], "--controllers: unknown controller 'nope'"),
    (["--param", "gait.stretch=1", "--backend", "mpi"], "--backend: must be one of serial, process, ray"),
    (["--param", "gait.stretch=1", "--workers", "0"], "--workers: must be >= 1"),
    (["--param", "gait.stretch=1", "--duration", "-1"], "--duration:"),
    (["--param", "plant.seed=1", "--seed", "2"], "--seed: plant.seed is already swept"),
    (["--seed", "0,x"], "--seed: seeds are integers"),
    ([], "--param: give at least one"),
])
def test_cli_sweep_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, words):
    out = tmp_path / "never"
    assert _exit(["sweep", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("exowalk: error: ") and words in err, err
    assert not out.exists()  # nothing ran, nothing was written


@pytest.mark.skipif(HAS_RAY, reason="ray is installed")
def test_cli_ray_backend_without_ray_is_a_clear_error(tmp_path, capsys):
    assert _exit(["sweep", "--param", "gait.stretch=1", "--backend", "ray", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ray is not installed" in err and "exowalk[ray]" in err


@pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (the optional extra exowalk[ray])")
def test_ray_backend_matches_serial(tmp_path):
    from exowalk.config import ExowalkConfig
    from exowalk.sweep import parse_seeds
    from exowalk.sweep.grid import build_points
    from exowalk.sweep.runner import make_jobs, run_jobs

    jobs = make_jobs(build_points(ExowalkConfig(), [parse_seeds("0,1")]).points, ("pd",), 1.0)
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    a = {r["job"]: strip(r) for r in run_jobs(jobs, "serial")}
    b = {r["job"]: strip(r) for r in run_jobs(jobs, "ray", workers=2)}
    assert a == b


def test_cli_existing_sweep_needs_resume(tmp_path, capsys):
    (tmp_path / "sweep.csv").write_text("job,x\n")
    assert _exit(["sweep", "--param", "gait.stretch=1", "--out", str(tmp_path)]) == 2
    assert "add --resume" in capsys.readouterr().err


def test_sweep_figure_from_the_csv_only(tmp_path):
    """Categorical values (list literals), a second swept path and a failed job are drawn;
    a csv without a finished job gives no figure."""
    from exowalk.analysis.figures_sweep import sweep_figure
    from exowalk.sweep.results import header

    cols = header(("control.pd.K_cp", "plant.seed"))
    lines = [",".join(cols)]
    job = 0
    for kcp in ('"[1,2,3,4,5,6]"', "100"):
        for seed in ("0", "1"):
            for c in ("pd", "arc"):
                for j in (*JOINTS, "mean"):
                    lines.append(f"{job},{kcp},{seed},{c},{j},ok,1.0,{1.5 + job * 0.1},2.0,0,0,0.1,")
                job += 1
    lines.append(f"{job},100,2,pd,,error,,,,,,0.1,boom")
    (tmp_path / "sweep.csv").write_text("\n".join(lines) + "\n")
    png = sweep_figure(tmp_path / "sweep.csv", tmp_path / "sweep.png")
    assert png is not None and png.stat().st_size > 10_000
    (tmp_path / "bad.csv").write_text(",".join(cols) + "\n" + lines[-1] + "\n")
    assert sweep_figure(tmp_path / "bad.csv", tmp_path / "bad.png") is None
    assert not (tmp_path / "bad.png").exists()
