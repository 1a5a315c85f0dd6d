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

Every run is a :class:`~exowalk.studies.walks.Walk` (:func:`study_requests`), so the study runs
on the walk pool and ``exowalk reproduce`` runs its walks beside the other sections' (a walk
another section declares too runs once); :func:`write_study` writes the files from the results.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from exowalk.analysis.metrics import cycle_rmse
from exowalk.joints import JOINTS
from exowalk.studies.speed_change import speed_change_rows

__all__ = ["MODEL_ERRORS", "SPEED_WALKS", "STUDY", "cycle_rmse", "model_config", "run_model_study", "speed_change_rows",
           "study_requests", "write_study", "write_tune"]

STUDY = ("pd", "pd-matched", "pd-ff", "arc-paper", "arc")
SEED_CONTROLLERS = ("pd", "pd-matched", "arc")  # on the further seeds
ERROR_CONTROLLERS = ("pd", "pd-ff", "arc")  # under each model error
MODEL_ERRORS = (("wearer 55 kg, model 73 kg", {"body": {"mass": 55.0}}, {"body_mass": 73.0}),
                ("wearer 95 kg, model 73 kg", {"body": {"mass": 95.0}}, {"body_mass": 73.0}),
                ("exo links x1, model x0.7", {}, {"mass_scale": 0.7}),
                ("exo links x1, model x1.3", {}, {"mass_scale": 1.3}))
#: the speed change's walks: (D gait-locked, controller, memory label, speed rule 5 on)
SPEED_WALKS = ((True, "arc-phase", "phase", True), (True, "arc", "time", True),
               (False, "arc-phase", "phase", True), (False, "arc", "time", True),
               (True, "arc-phase", "phase (no speed rule)", False))


def _with(cfg, plant_update: dict, nominal: dict):
    from exowalk.config import config_from_dict

    data = cfg.model_dump(mode="json")
    for sec, vals in plant_update.items():
        data[sec].update(vals)
    data["control"]["nominal"].update(nominal)
    return config_from_dict(data)


def model_config(cfg):
    """The study's configuration: ``cfg`` with ``control.arc.design = "model"``."""
    cfg = _with(cfg, {}, {})
    cfg.control.arc.design = "model"
    return cfg


def _walks(cfg, controllers, duration, d_seed, label: str) -> list:
    from exowalk.studies.walks import Request, Walk

    return [Request(Walk.of(cfg, name, d_seed, duration, label=f"{label}: {name}")) for name in controllers]


def study_requests(cfg, folder: Path, duration: float | None = None, seed: int | None = None,
                   long_walk: float = 300.0, seeds=(1, 2, 3, 4), speed_change: bool = True) -> dict[str, list]:
    """The study's walks by part (``compare``, ``seeds``, ``long_walk``, ``model_error``,
    ``speed_change``), each a list of :class:`~exowalk.studies.walks.Request`; ``cfg`` is put
    on the model design first (:func:`model_config`)."""
    from exowalk.studies.comparison import comparison_requests
    from exowalk.studies.walks import Request, Walk

    cfg = model_config(cfg)
    parts = {"compare": comparison_requests(cfg, Path(folder) / "compare", STUDY, duration, seed, figures=True,
                                            logs="none", label="model design: ")}
    parts["seeds"] = [r for s in seeds for r in _walks(cfg, SEED_CONTROLLERS, duration, s, f"seed {s}")]
    parts["long_walk"] = [Request(Walk.of(cfg, "arc", seed, long_walk, label=f"long walk {long_walk:g} s"),
                                  (("cycle_rmse",), ("at_limit",)))]
    parts["model_error"] = [r for case, plant_update, nominal in MODEL_ERRORS
                            for r in _walks(_with(cfg, plant_update, nominal), ERROR_CONTROLLERS, duration, seed,
                                            f"model error: {case}")]
    parts["speed_change"] = []
    if speed_change:
        for locked, name, memory, rule in SPEED_WALKS:
            parts["speed_change"].append(Request(Walk.of(
                cfg, name, seed, None, kind="speed_change", label=f"speed change: {memory}",
                gait_locked=locked, memory=memory, speed_rule=rule), (("rows",),)))
    return parts


def _rows(results, requests, **keys) -> list[dict]:
    """One row per joint of each run: RMSE over the run and over its last gait cycle."""
    from exowalk.studies.walks import raise_error, result_of

    rows = []
    for r in requests:
        res = result_of(results, r.walk)
        if res["status"] != "ok":
            raise_error(res)
        m = res["metrics"]["joints"]
        for j in JOINTS:
            last = m[j]["per_cycle"]["rmse_deg"]
            rows.append(dict(keys, controller=r.walk.controller, joint=j, rmse_deg=m[j]["rmse_deg"],
                             rmse_last_deg=last[-1] if last else np.nan))
    return rows


def write_tune(cfg, folder: Path) -> Path:
    """``tune.json``: the ``exowalk tune`` table of the study's configuration."""
    from exowalk.studies.tuning import design, tune_table

    head, rows, failed = tune_table(design(model_config(cfg)))
    Path(folder).mkdir(parents=True, exist_ok=True)
    path = Path(folder) / "tune.json"
    path.write_text(json.dumps({"header": head, "rows": rows, "failed": failed}, indent=1))
    return path


def write_study(cfg, folder: Path, parts: dict[str, list], results: dict, long_walk: float = 300.0,
                seeds=(1, 2, 3, 4)) -> dict:
    """The study's files from its walks' results (the module docstring, but ``tune.json``:
    :func:`write_tune`); returns the comparison's ``{name: metrics}``."""
    import pandas as pd

    from exowalk.studies.comparison import write_comparison
    from exowalk.studies.walks import raise_error, result_of

    folder = Path(folder)
    (folder / "compare").mkdir(parents=True, exist_ok=True)
    compared = {}
    for r in parts["compare"]:
        res = result_of(results, r.walk)
        if res["status"] != "ok":
            raise_error(res)
        compared[r.walk.controller] = res["metrics"]
    write_comparison(folder / "compare", compared)

    per_seed = len(SEED_CONTROLLERS)
    seed_rows = []
    for i, s in enumerate(seeds):
        seed_rows += _rows(results, parts["seeds"][i * per_seed:(i + 1) * per_seed], seed=s)
    pd.DataFrame(seed_rows, columns=["seed", "controller", "joint", "rmse_deg", "rmse_last_deg"]).to_csv(
        folder / "seeds.csv", index=False)

    res = result_of(results, parts["long_walk"][0].walk)
    if res["status"] != "ok":
        raise_error(res)
    t0, cyc = res["outputs"][("cycle_rmse",)]
    at_lim, ticks = res["outputs"][("at_limit",)]
    df = pd.DataFrame(cyc, columns=list(JOINTS))
    df.insert(0, "t_start", t0)
    df.insert(0, "cycle", np.arange(len(df)) + 1)
    df["mean"] = cyc.mean(axis=1) if len(cyc) else []
    df.to_csv(folder / "long_walk.csv", index=False)
    (folder / "long_walk.json").write_text(json.dumps({
        "duration_s": long_walk, "at_limit_ticks": at_lim, "ticks": ticks,
        "at_limit_share": at_lim / max(ticks, 1)}, indent=1))

    per_case = len(ERROR_CONTROLLERS)
    err_rows = []
    for i, (case, _, _) in enumerate(MODEL_ERRORS):
        err_rows += _rows(results, parts["model_error"][i * per_case:(i + 1) * per_case], case=case)
    pd.DataFrame(err_rows, columns=["case", "controller", "joint", "rmse_deg", "rmse_last_deg"]).to_csv(
        folder / "model_error.csv", index=False)

    if parts["speed_change"]:
        sp_rows = []
        for r in parts["speed_change"]:
            res = result_of(results, r.walk)
            if res["status"] != "ok":
                raise_error(res)
            sp_rows += res["outputs"][("rows",)]
        pd.DataFrame(sp_rows).to_csv(folder / "speed_change.csv", index=False)
    return compared


def long_walk_line(folder: Path) -> str:
    """``long walk: 300 s, 57 cycles, last 0.053 deg`` from ``long_walk.csv``."""
    import pandas as pd

    lw = json.loads((Path(folder) / "long_walk.json").read_text())
    df = pd.read_csv(Path(folder) / "long_walk.csv")
    last = df["mean"].iloc[-1] if len(df) else float("nan")
    return f"long walk: {lw['duration_s']:g} s, {len(df)} cycles, last {last:.3f} deg"


def run_model_study(cfg, folder: Path, duration: float | None = None, seed: int | None = None,
                    long_walk: float = 300.0, seeds=(1, 2, 3, 4), speed_change: bool = True,
                    echo=print, workers: int | None = 0) -> dict:
    """Every run of "ARC designed for this plant" into ``folder`` (the module docstring).

    Parameters
    ----------
    cfg : ExowalkConfig
        The configuration (the study puts it on ``control.arc.design = "model"``).
    folder : Path
        Gets ``compare/``, ``seeds.csv``, ``long_walk.csv/.json``, ``model_error.csv``,
        ``speed_change.csv`` and ``tune.json``.
    duration : float, optional
        Seconds of each walk but the long one and the speed change (default ``gait.duration``).
    seed : int, optional
        Seed of D_d (default ``plant.seed``).
    long_walk : float, default 300
        Seconds of the long walk of the model-design ARC.
    seeds : sequence of int
        Further seeds of D_d for pd, pd-matched and arc.
    speed_change : bool, default True
        Also the walks through a change of speed.
    echo : callable, default print
        Receives one line per part.
    workers : int, optional
        Processes (default 0: here, one after the other; None: the cores).

    Returns
    -------
    dict
        The comparison's ``{name: metrics}``.
    """
    from exowalk.studies.walks import run_walks

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_tune(cfg, folder)
    parts = study_requests(cfg, folder, duration, seed, long_walk, seeds, speed_change)
    results = run_walks([r for rs in parts.values() for r in rs], workers)
    compared = write_study(cfg, folder, parts, results, long_walk, seeds)
    from exowalk.studies.comparison import comparison_figures

    comparison_figures(folder / "compare")
    echo(long_walk_line(folder))
    return compared
