"""ARC on the real MuJoCo plant: the torque logged in simulation is the torque a fresh
controller gives when stepped by hand with the logged inputs; and ``exowalk compare``."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from exowalk.config import ExowalkConfig
from exowalk.control.registry import make_controller
from exowalk.planning import plan_gait
from exowalk.planning.trajectory import Reference


@pytest.fixture(scope="module")
def setup():
    cfg = ExowalkConfig()
    return cfg, plan_gait(cfg).trajectory


@pytest.mark.parametrize("design", ["paper", "model"])
def test_same_torque_in_simulation_and_stepped_by_hand(setup, design):
    from exowalk.config import config_from_dict
    from exowalk.sim.loop import reference_table, simulate

    _, tr = setup
    cfg = config_from_dict({"control": {"arc": {"design": design}}})
    # across the start of learning; the model design applies what it learned one cycle later
    dur = tr.periodic_start + 0.5 + (tr.period if design == "model" else 0.0)
    log = simulate(cfg, make_controller("arc", cfg, tr), tr, duration=dur, seed=3)
    assert not cfg.plant.drive.quantize  # the log holds the measured state
    QD, DQD, DDQD = reference_table(tr, log.t)
    fresh = make_controller("arc", cfg, tr)
    for k in range(len(log.t)):
        ref = Reference(q=QD[k], dq=DQD[k], ddq=DDQD[k], t=log.t[k])
        ref.phase = tr.phase(float(log.t[k]))
        tau = fresh.step(float(log.t[k]), log.q[k].copy(), log.dq[k].copy(), ref)
        assert np.array_equal(tau, log.tau_cmd[k]), k
    assert np.array_equal(fresh.signals()["phi"], log.signals["phi"][-1])
    assert np.any(log.signals["phi"][-1] != 0.0)  # learning was on


def test_compare_writes_the_contract_files(setup, tmp_path):
    from exowalk.analysis.figures_compare import compare_sections
    from exowalk.studies.comparison import run_comparison

    cfg, _ = setup
    res = run_comparison(cfg, tmp_path, ("pd", "arc-noobserver"), duration=0.6, seed=1, figures=True,
                         echo=lambda *_: None)
    df = pd.read_csv(tmp_path / "comparison.csv")
    assert list(df.columns) == ["joint", "controller", "mae_deg", "rmse_deg"]
    assert len(df) == 12 and set(df["controller"]) == {"pd", "arc-noobserver"}
    assert np.isfinite(df[["mae_deg", "rmse_deg"]].to_numpy()).all()
    assert (df["rmse_deg"] >= df["mae_deg"] - 1e-12).all()  # RMSE >= MAE always
    row = df[(df.controller == "pd") & (df.joint == "lkp")].iloc[0]
    assert row.rmse_deg == pytest.approx(res["pd"]["joints"]["lkp"]["rmse_deg"], rel=1e-5)
    assert (tmp_path / "comparison.png").stat().st_size > 0
    assert (tmp_path / "arc-noobserver" / "log.csv").exists()
    assert (tmp_path / "arc-noobserver" / "fig13_arc-noobserver.png").exists()
    secs = compare_sections(tmp_path, report_dir=tmp_path.parent)
    assert secs and secs[0].figures[0].path.endswith("comparison.png")


def test_compare_cli_bad_controller_one_line_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "exowalk", "compare", "--controllers", "pd,nope",
                        "--duration", "0.1", "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "nope" in lines[0] and "Traceback" not in r.stderr
