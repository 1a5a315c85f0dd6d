"""The runs behind the report's "ARC designed for this plant" (``exowalk reproduce``).

``run_model_study(cfg, folder, ...)`` writes plain files into ``folder`` that
``analysis.section_arc_model`` draws and judges against the targets of docs/tuning.md:

- ``compare/``: ``exowalk compare`` of pd, pd-matched, pd-ff, arc-paper and arc (the model
  design) on one plant, seed and reference (``comparison.csv``, ``comparison_cycles.csv``);
- ``seeds.csv``: ``seed, controller, joint, rmse_deg, rmse_last_deg`` for pd, pd-matched and arc
  on further seeds of D_d;
- ``long_walk.csv``: ``cycle, t_start, <joint>..., mean`` RMSE per gait cycle of a long walk
  of the model-design ARC, and ``long_walk.json`` its torque at the limit;
- ``model_error.csv``: ``case, controller, joint, rmse_deg, rmse_last_deg`` with the controller's
  model built from 73 kg / mass_scale 1 while the plant's wearer is 55 or 95 kg, and with
  ``control.nominal.mass_scale`` 0.7 and 1.3 on the default plant;
- ``speed_change.csv``: ``disturbance, memory, cycle, t_start, mean_rmse_deg, period_s`` of a walk
  whose speed changes by k = 1.25 mid-way (``SpeedSchedule``), with the phase and the time memory,
  and (memory ``phase (no speed rule)``) the phase memory without rule 5 of docs/tuning.md;
- ``tune.json``: the ``exowalk tune`` table.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from exowalk.joints import JOINTS

STUDY = ("pd", "pd-matched", "pd-ff", "arc-paper", "arc")
MODEL_ERRORS = (("wearer 55 kg, model 73 kg", {"body": {"mass": 55.0}}, {"body_mass": 73.0}),
                ("wearer 95 kg, model 73 kg", {"body": {"mass": 95.0}}, {"body_mass": 73.0}),
                ("exo links x1, model x0.7", {}, {"mass_scale": 0.7}),
                ("exo links x1, model x1.3", {}, {"mass_scale": 1.3}))


def cycle_rmse(log) -> tuple[np.ndarray, np.ndarray]:
    """(start times, RMSE [deg] per whole gait cycle and joint) of a SimLog."""
    from exowalk.analysis.metrics import cycle_windows, rmse_deg

    w = cycle_windows(log.t, log.period, log.periodic_start)
    e = log.q - log.qd
    return np.array([t0 for _, _, t0 in w]), np.array([rmse_deg(e[a:b]) for a, b, _ in w]).reshape(-1, len(JOINTS))


def _with(cfg, plant_update: dict, nominal: dict):
    from exowalk.config import config_from_dict

    data = cfg.model_dump(mode="json")
    for sec, vals in plant_update.items():
        data[sec].update(vals)
    data["control"]["nominal"].update(nominal)
    return config_from_dict(data)


def _runs(cfg, traj, names, duration, d_seed, **keys) -> list[dict]:
    """Simulate each controller of ``names``; one row per joint: RMSE over the run and over its
    last gait cycle (``SimLog.metrics``' per-cycle RMSE); ``d_seed`` seeds D_d, ``keys`` label the rows."""
    from exowalk.control.registry import make_controller
    from exowalk.sim.loop import simulate

    rows = []
    for name in names:
        log = simulate(cfg, make_controller(name, cfg, traj), traj, duration=duration, seed=d_seed)
        m = log.metrics()["joints"]
        for j in JOINTS:
            last = m[j]["per_cycle"]["rmse_deg"]
            rows.append(dict(keys, controller=name, joint=j, rmse_deg=m[j]["rmse_deg"],
                             rmse_last_deg=last[-1] if last else np.nan))
    return rows


def speed_change_rows(cfg, traj, name: str, seed, *, gait_locked: bool, memory: str, k: float = 1.25,
                      switch: int = 4, after: int = 4, controller=None) -> list[dict]:
    """Mean RMSE per gait cycle of ``name`` (or of ``controller``, labelled ``memory``) when the
    walk slows by ``k`` after ``switch`` cycles.

    ``gait_locked``: the periodic disturbance D follows the gait (D at the time the original-
    speed gait would be at the same phase; Assumption 1 for a gait of changing speed), else it
    keeps the clock's period (the plant's default), which no gait-indexed memory can learn."""
    from exowalk.control.registry import make_controller
    from exowalk.model.disturbances import periodic
    from exowalk.planning.trajectory import SpeedSchedule
    from exowalk.sim.loop import simulate
    from exowalk.sim.plant import MujocoPlant

    sched = SpeedSchedule(traj, k, switch)
    dur = traj.periodic_start + switch * traj.period + after * k * traj.period + 0.01
    dt = 1.0 / cfg.control.rate_hz
    s = cfg.plant.seed if seed is None else int(seed)
    plant = MujocoPlant(cfg, seed=s, horizon=dur, gait_period=traj.period)
    if gait_locked and cfg.plant.disturbance.enabled:
        t = np.arange(plant.dist_periodic.shape[0]) * dt
        t_sw = traj.periodic_start + switch * traj.period
        t_gait = np.where(t < t_sw, t, t_sw + (t - t_sw) / k)
        plant.dist_periodic[:] = periodic(t_gait, traj.period, cfg.plant.disturbance)
        plant._dist[:] = plant.dist_periodic + plant.dist_nonperiodic
    ctl = make_controller(name, cfg, traj) if controller is None else controller
    log = simulate(cfg, ctl, sched, duration=dur, seed=s, plant=plant)
    e = np.rad2deg(log.q - log.qd)
    edges = [traj.periodic_start + c * traj.period for c in range(switch + 1)]
    edges += [edges[-1] + c * k * traj.period for c in range(1, after + 1)]
    rows = []
    for c in range(len(edges) - 1):
        sel = (log.t >= edges[c]) & (log.t < edges[c + 1])
        rows.append({"disturbance": "gait-locked" if gait_locked else "clock", "memory": memory,
                     "cycle": c + 1, "t_start": edges[c],
                     "mean_rmse_deg": float(np.sqrt((e[sel] ** 2).mean(axis=0)).mean()),
                     "period_s": traj.period if c < switch else k * traj.period})
    return rows


def run_model_study(cfg, folder: Path, duration: float | None = None, seed: int | None = None,
                    long_walk: float = 300.0, seeds=(1, 2, 3, 4), speed_change: bool = True,
                    echo=print) -> dict:
    """Every run of the study into ``folder`` (see the module docstring); returns the metrics of
    its comparison (``run_comparison``'s, by controller)."""
    import pandas as pd

    from exowalk.cli.compare_cmd import run_comparison
    from exowalk.cli.tune_cmd import tune_table
    from exowalk.control.model_build import model_design
    from exowalk.control.registry import make_controller
    from exowalk.planning import plan_gait
    from exowalk.sim.loop import simulate

    folder.mkdir(parents=True, exist_ok=True)
    cfg = _with(cfg, {}, {})
    cfg.control.arc.design = "model"
    traj = plan_gait(cfg).trajectory
    head, rows, failed = tune_table(model_design(cfg, traj))
    (folder / "tune.json").write_text(json.dumps({"header": head, "rows": rows, "failed": failed}, indent=1))
    (folder / "compare").mkdir(exist_ok=True)
    compared = run_comparison(cfg, folder / "compare", STUDY, duration, seed, figures=True, echo=echo, logs="none")

    seed_rows = []
    for s in seeds:
        seed_rows += _runs(cfg, traj, ("pd", "pd-matched", "arc"), duration, s, seed=s)
        echo(f"seed {s}: done")
    pd.DataFrame(seed_rows, columns=["seed", "controller", "joint", "rmse_deg", "rmse_last_deg"]).to_csv(
        folder / "seeds.csv", index=False)

    log = simulate(cfg, make_controller("arc", cfg, traj), traj, duration=long_walk, seed=seed)
    t0, cyc = cycle_rmse(log)
    df = pd.DataFrame(cyc, columns=list(JOINTS))
    df.insert(0, "t_start", t0)
    df.insert(0, "cycle", np.arange(len(df)) + 1)
    df["mean"] = cyc.mean(axis=1) if len(cyc) else []
    df.to_csv(folder / "long_walk.csv", index=False)
    at_lim = int(np.sum(np.abs(log.tau) >= log.torque_limit - 1e-9))
    (folder / "long_walk.json").write_text(json.dumps({
        "duration_s": long_walk, "at_limit_ticks": at_lim, "ticks": int(log.tau.size),
        "at_limit_share": at_lim / max(log.tau.size, 1)}, indent=1))
    last = df["mean"].iloc[-1] if len(df) else float("nan")
    echo(f"long walk: {long_walk:g} s, {len(df)} cycles, last {last:.3f} deg")

    err_rows = []
    for case, plant_update, nominal in MODEL_ERRORS:
        c = _with(cfg, plant_update, nominal)
        err_rows += _runs(c, plan_gait(c).trajectory, ("pd", "pd-ff", "arc"), duration, seed, case=case)
        echo(f"model error: {case}: done")
    pd.DataFrame(err_rows, columns=["case", "controller", "joint", "rmse_deg", "rmse_last_deg"]).to_csv(
        folder / "model_error.csv", index=False)

    if not speed_change:
        return compared
    from exowalk.control.model_build import make_model_arc

    sp_rows = []
    for locked in (True, False):
        for name, memory in (("arc-phase", "phase"), ("arc", "time")):
            sp_rows += speed_change_rows(cfg, traj, name, seed, gait_locked=locked, memory=memory)
    sp_rows += speed_change_rows(cfg, traj, "arc-phase", seed, gait_locked=True, memory="phase (no speed rule)",
                                 controller=make_model_arc(cfg, traj, name="arc-phase", memory="phase",
                                                           speed_rule=False))
    pd.DataFrame(sp_rows).to_csv(folder / "speed_change.csv", index=False)
    echo("speed change: done")
    return compared
