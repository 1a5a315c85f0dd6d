"""Sweep jobs on the backends: bit-identical numbers, failing jobs recorded, interrupt + resume."""

import csv
import json
import multiprocessing as mp
import os
import threading

import pytest

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.sweep import parse_param, parse_seeds, run_sweep
from exowalk.sweep.grid import build_points
from exowalk.sweep.runner import _start_method, make_jobs, run_job, run_jobs

BASE = ExowalkConfig()


def _strip(res):
    return {k: v for k, v in res.items() if k != "wall_s"}


def _rows(path):
    """sweep.csv rows without the wall time, in grid order."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_s")
    return sorted(rows, key=lambda r: (int(r["job"]), r["joint"]))


@pytest.fixture(scope="module")
def jobs():
    # a planner parameter (two plans, cached per worker) x a seed x a learning controller
    g = build_points(BASE, [parse_param("gait.stretch=1.5,2"), parse_seeds("0,3")])
    return make_jobs(g.points, ("pd", "arc-rlc"), duration=1.0)


@pytest.fixture(scope="module")
def serial(jobs):
    return {r["job"]: r for r in run_jobs(jobs, "serial")}


def test_serial_results(jobs, serial):
    assert sorted(serial) == list(range(8))
    for r in serial.values():
        assert r["status"] == "ok", r
        assert set(r["joints"]) == set(JOINTS)
        rm = [v["rmse_deg"] for v in r["joints"].values()]
        assert r["mean"]["rmse_deg"] == pytest.approx(sum(rm) / 6, rel=1e-15)
        assert all(0 < v["mae_deg"] <= v["rmse_deg"] <= v["max_abs_deg"] for v in r["joints"].values())
        assert r["sim_s"] == pytest.approx(1.0)
    # the swept values reach the runs: another seed or stretch changes the numbers
    assert serial[0]["mean"] != serial[2]["mean"] and serial[0]["mean"] != serial[4]["mean"]


def test_process_pool_is_bit_identical_to_serial(jobs, serial):
    # fork from a single-threaded process (the CLI; plain pytest), forkserver under xdist
    if "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        assert _start_method() == "fork"
    proc = {r["job"]: r for r in run_jobs(jobs, "process", workers=2)}
    assert sorted(proc) == sorted(serial)
    for k in serial:
        assert _strip(proc[k]) == _strip(serial[k])  # floats compared with ==


def test_one_job_alone_equals_its_place_in_the_sweep(jobs, serial):
    """Independent of worker count and of what ran before in the worker (the plan cache)."""
    assert _strip(run_job(jobs[5])) == _strip(serial[5])


def test_a_failing_job_is_recorded_and_the_others_finish(tmp_path):
    axes = [parse_param("gait.step.L_S=0.66,3")]  # a 3 m step is out of the legs' reach
    out = run_sweep(BASE, axes, ("pd",), tmp_path, duration=1.0, backend="process", workers=2,
                    progress=False, command=["test"])
    assert (out.ok, out.failed) == (1, 1)
    with open(out.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    bad = [r for r in rows if r["status"] == "error"]
    good = [r for r in rows if r["status"] == "ok"]
    assert len(bad) == 1 and bad[0]["gait.step.L_S"] == "3" and "unreachable" in bad[0]["error"]
    assert len(good) == 7 and {r["gait.step.L_S"] for r in good} == {"0.66"}
    meta = json.loads(out.json.read_text())
    assert meta["status"] == "complete" and meta["jobs"] == {"skipped": 0, "ok": 1, "failed": 1}


def _dies_on_job_1(job):
    if job["job"] == 1:
        os._exit(3)
    return {"job": job["job"], "params": job["params"], "controller": job["controller"],
            "status": "ok", "error": "", "wall_s": 0.0,
            "joints": {j: dict(mae_deg=1.0, rmse_deg=1.0, max_abs_deg=1.0, at_limit_ticks=0, saturated_ticks=0)
                       for j in JOINTS},
            "mean": dict(mae_deg=1.0, rmse_deg=1.0, max_abs_deg=1.0, at_limit_ticks=0, saturated_ticks=0)}


def test_a_dead_worker_fails_its_jobs_without_a_traceback():
    g = build_points(BASE, [parse_seeds("0,1,2")])
    res = list(run_jobs(make_jobs(g.points, ("pd",), 1.0), "process", workers=1, job_fn=_dies_on_job_1))
    assert sorted(r["job"] for r in res) == [0, 1, 2]
    by = {r["job"]: r for r in res}
    assert by[1]["status"] == "error" and "worker process died" in by[1]["error"]


def test_interrupted_sweep_keeps_its_jobs_and_resume_runs_only_the_rest(tmp_path):
    axes = [parse_param("control.pd.K_cp=150,250"), parse_seeds("0,1")]
    calls = []

    def interrupt_third(job):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(job["job"])
        return run_job(job)

    a = tmp_path / "a"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(BASE, axes, ("pd",), a, duration=1.0, backend="serial", progress=False, job_fn=interrupt_third)
    assert calls == [0, 1]
    assert sorted({r["job"] for r in _rows(a / "sweep.csv")}) == ["0", "1"]
    assert json.loads((a / "sweep.json").read_text())["status"] == "interrupted"

    # without --resume an existing sweep is not overwritten
    with pytest.raises(ExowalkError, match="--resume"):
        run_sweep(BASE, axes, ("pd",), a, duration=1.0, backend="serial", progress=False)
    # resuming with another base config or duration is refused
    other = config_from_dict({"plant": {"timestep": 0.00025}})
    with pytest.raises(ExowalkError, match="another base config"):
        run_sweep(other, axes, ("pd",), a, duration=1.0, backend="serial", progress=False, resume=True)
    with pytest.raises(ExowalkError, match="--duration"):
        run_sweep(BASE, axes, ("pd",), a, duration=2.0, backend="serial", progress=False, resume=True)

    ran = []

    def count(job):
        ran.append(job["job"])
        return run_job(job)

    out = run_sweep(BASE, axes, ("pd",), a, duration=1.0, backend="serial", progress=False, resume=True,
                    job_fn=count)
    assert sorted(ran) == [2, 3] and out.skipped == 2 and out.ok == 2
    meta = json.loads((a / "sweep.json").read_text())
    assert meta["status"] == "complete" and meta["jobs"] == {"skipped": 2, "ok": 2, "failed": 0}
    assert [r["status"] for r in meta["previous_runs"]] == ["interrupted"]
    # a second resume has nothing to do
    out = run_sweep(BASE, axes, ("pd",), a, duration=1.0, backend="serial", progress=False, resume=True,
                    job_fn=count)
    assert sorted(ran) == [2, 3] and out.skipped == 4
    # and the result is the uninterrupted sweep's, bit for bit
    b = tmp_path / "b"
    run_sweep(BASE, axes, ("pd",), b, duration=1.0, backend="process", workers=2, progress=False)
    assert _rows(a / "sweep.csv") == _rows(b / "sweep.csv")


def test_resume_reruns_failed_and_partial_jobs(tmp_path):
    axes = [parse_seeds("0,1")]
    out = run_sweep(BASE, axes, ("pd",), tmp_path, duration=1.0, backend="serial", progress=False)
    path = out.csv
    lines = path.read_text().splitlines(keepends=True)
    assert len(lines) == 1 + 2 * 7
    # job 1's last rows lost (a kill in the middle of a write), job 0 marked failed
    lines = lines[:1] + [ln.replace(",ok,", ",error,") if ln.startswith("0,") else ln for ln in lines[1:-3]]
    path.write_text("".join(lines) + "1,1,pd,lh")
    ran = []

    def count(job):
        ran.append(job["job"])
        return run_job(job)

    out = run_sweep(BASE, axes, ("pd",), tmp_path, duration=1.0, backend="serial", progress=False, resume=True,
                    job_fn=count)
    assert sorted(ran) == [0, 1]
    rows = _rows(path)
    assert len(rows) == 14 and all(r["status"] == "ok" for r in rows)
    # another set of swept paths cannot resume into this file
    with pytest.raises(ExowalkError, match="columns"):
        run_sweep(BASE, [parse_param("gait.stretch=2")], ("pd",), tmp_path, duration=1.0, backend="serial",
                  progress=False, resume=True)
