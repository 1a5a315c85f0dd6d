"""The comparison (the paper's Fig. 16): every controller on one plant, disturbances, seed and reference.

Each controller of ``controllers`` walks ``duration`` seconds (default ``gait.duration``) on
seed ``seed`` of D_d (default ``plant.seed``) with the configuration ``cfg``: one
:class:`~exowalk.studies.walks.Walk` each (:func:`comparison_requests`), on the walk pool.
From their metrics (:func:`exowalk.analysis.metrics.of_log`, in degrees) it writes into the
folder:

- ``comparison.csv``: ``joint, controller, mae_deg, rmse_deg`` (MAE_j = mean |e_j|, RMSE_j =
  sqrt(mean e_j^2) over the whole walk, e = q - q_d);
- ``comparison_cycles.csv``: ``controller, cycle, t_start, joint, rmse_deg``, the RMSE over each
  whole gait cycle [t0 + c T, t0 + (c + 1) T) of the periodic part (does the learning converge?);
- with ``figures``: ``comparison.png`` (Fig. 16) and ``comparison_cycles.png``;
- per ``logs`` (``all``; ``main``: pd and arc only; ``none``) each run's ``<name>/log.csv`` +
  ``metrics.json``, and for an ARC run with a log its Figs. 11-14.

What ``exowalk compare`` runs; ``exowalk reproduce`` runs it with the paper's gains
(:data:`PAPER_CONTROLLERS`) and again with the output read as motor-side torque.
"""

from __future__ import annotations

from pathlib import Path

from exowalk.errors import ExowalkError

#: the paper's controllers: PD and the ARC variants (what ``exowalk reproduce`` compares, with the
#: paper's gains)
PAPER_CONTROLLERS = ("pd", "arc", "arc-partial", "arc-noobserver", "rbf", "arc-rlc")
#: ``exowalk compare``'s default: also the fair baselines and the paper's literal ARC beside the
#: ARC of ``control.arc.design`` (the model design by default)
DEFAULT_CONTROLLERS = ("pd", "pd-matched", "pd-ff", "arc-paper", "arc", "arc-partial", "arc-noobserver", "rbf",
                       "arc-rlc")
LOGS = ("all", "main", "none")
MAIN = ("pd", "arc")  # the runs ``logs="main"`` keeps


def check_comparison(cfg, controllers, seed: int | None, logs: str) -> None:
    """The arguments of :func:`run_comparison`, checked before anything runs or is written.

    Raises
    ------
    ExowalkError
        An unknown controller (``--controllers``), a seed that is no ``plant.seed``
        (``--seed``), ``logs`` not all, main or none (``--logs``).
    """
    from exowalk.control.registry import names
    from exowalk.studies.checks import check_seed

    if logs not in LOGS:
        raise ExowalkError("--logs", f"must be all, main or none, got {logs!r}")
    known = names()
    for c in controllers:
        if c not in known:
            raise ExowalkError("--controllers", f"unknown controller {c!r}; known: {', '.join(known)}")
    check_seed(cfg, seed)


def kept(name: str, logs: str) -> bool:
    """Whether ``logs`` keeps the log of run ``name``."""
    return logs == "all" or (logs == "main" and name in MAIN)


def comparison_requests(cfg, folder: Path, controllers, duration: float | None = None, seed: int | None = None,
                        figures: bool = True, logs: str = "all", report_dir: Path | None = None,
                        tracking: tuple = (), label: str = "") -> list:
    """The walks of the comparison (one per controller) and what each must write.

    A kept run writes its log and metrics.json into ``folder/<name>``; with ``figures`` an
    ARC run's Figs. 11-14 are drawn there too (paths relative to ``report_dir``); the runs
    named in ``tracking`` also draw Figs. 7-10 (``exowalk reproduce``); ``label`` prefixes each
    walk's label (the progress bar's words)."""
    from exowalk.studies.walks import Request, Walk

    out = []
    for name in controllers:
        sub = Path(folder) / name
        outputs = []
        if kept(name, logs):
            outputs.append(("log", str(sub)))
            if name in tracking:
                outputs.append(("tracking", str(sub), name, None if report_dir is None else str(report_dir)))
            if figures and name.startswith("arc"):
                outputs.append(("learning", str(sub), name, None if report_dir is None else str(report_dir)))
        out.append(Request(Walk.of(cfg, name, seed, duration, label=f"{label}{name}"), tuple(outputs)))
    return out


def summary_line(name: str, m: dict, wall_s: float | None = None) -> str:
    """One line of a run: seconds simulated (and in what wall time), RMSE per joint [deg]."""
    took = "" if wall_s is None else f" in {wall_s:.1f} s"
    return (f"{name}: {m['duration_s']:.1f} s{took}, "
            + ", ".join(f"{j} {v['rmse_deg']:.3f}" for j, v in m["joints"].items()) + "  (RMSE, deg)")


def write_comparison(folder: Path, metrics: dict[str, dict]) -> tuple[Path, Path]:
    """``comparison.csv`` and ``comparison_cycles.csv`` from ``{name: metrics}`` (the module docstring)."""
    import pandas as pd

    rows, cyc = [], []
    for name, m in metrics.items():
        for j, v in m["joints"].items():
            rows.append({"joint": j, "controller": name, "mae_deg": v["mae_deg"], "rmse_deg": v["rmse_deg"]})
            pc = v.get("per_cycle", {})
            for c, (t0, r) in enumerate(zip(pc.get("t_start", []), pc.get("rmse_deg", []))):
                cyc.append({"controller": name, "cycle": c, "t_start": t0, "joint": j, "rmse_deg": r})
    folder = Path(folder)
    a, b = folder / "comparison.csv", folder / "comparison_cycles.csv"
    pd.DataFrame(rows, columns=["joint", "controller", "mae_deg", "rmse_deg"]).to_csv(a, index=False,
                                                                                     float_format="%.6g")
    pd.DataFrame(cyc, columns=["controller", "cycle", "t_start", "joint", "rmse_deg"]).to_csv(
        b, index=False, float_format="%.6g")
    return a, b


def comparison_figures(folder: Path) -> None:
    """``comparison.png`` (Fig. 16) and ``comparison_cycles.png`` from the folder's CSVs."""
    from exowalk.analysis.figures_compare import comparison_figure, cycles_figure

    folder = Path(folder)
    comparison_figure(folder / "comparison.csv", folder / "comparison.png")
    cycles_figure(folder / "comparison_cycles.csv", folder / "comparison_cycles.png")


def run_comparison(cfg, folder: Path, controllers=DEFAULT_CONTROLLERS, duration: float | None = None,
                   seed: int | None = None, figures: bool = True, echo=print, logs: str = "all",
                   workers: int | None = 0) -> dict:
    """Simulate each controller on one plant, seed and reference; write the comparison files.

    What ``exowalk compare`` runs (the paper's Fig. 16: MAE and RMSE of ARC against PD).

    Parameters
    ----------
    cfg : ExowalkConfig
        One configuration for every run.
    folder : str or Path
        Gets ``comparison.csv`` (``joint, controller, mae_deg, rmse_deg``),
        ``comparison_cycles.csv`` (RMSE per gait cycle), their PNGs and each run's folder
        (created if missing).
    controllers : sequence of str
        Names for :func:`make_controller` (default: pd, the fair baselines and every ARC variant).
    duration : float, optional
        Seconds per run [s] (default ``cfg.gait.duration``).
    seed : int, optional
        Seed of D_d (default ``cfg.plant.seed``).
    figures : bool, default True
        Draw the PNGs.
    echo : callable, default print
        Receives one line per run as it finishes.
    logs : {"all", "main", "none"}
        Which runs keep their ``<name>/log.csv`` + ``metrics.json`` (and, for ARC, Figs.
        11-14): all, pd and arc only (writing 50 s logs dominates the run time), or none.
    workers : int, optional
        Processes for the walks (default 0: this process, one after the other; None: the
        cores). The numbers do not depend on it.

    Returns
    -------
    dict
        ``{name: metrics}``, each metrics.json's content (MAE / RMSE [deg] per joint,
        :func:`exowalk.analysis.metrics.of_log`).
    """
    from exowalk.studies.walks import metrics_by_controller, run_walks

    check_comparison(cfg, controllers, seed, logs)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    requests = comparison_requests(cfg, folder, controllers, duration, seed, figures, logs)
    done = run_walks(requests, workers,
                     on_done=lambda p, r: r["status"] == "ok" and echo(summary_line(p.walk.controller, r["metrics"],
                                                                                    r["loop_s"])))
    results = metrics_by_controller(requests, done)
    write_comparison(folder, results)
    if figures:
        comparison_figures(folder)
    return results
