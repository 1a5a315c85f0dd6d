"""One simulated walk and its files: what ``exowalk simulate`` runs.

:func:`prepare` checks the arguments and builds what the loop needs before the ``--out``
folder exists (on the suspended plant the plan, the model-design ARC and D_d come from the
disk cache of :mod:`exowalk.sim.prepare` when there); :func:`run` walks it and writes into the
folder ``log.csv`` (or ``log.parquet``, or both: ``log_format``) and ``metrics.json``
(:func:`exowalk.analysis.metrics.of_log`), and, with ``figures``, Figs. 7-10 of the run (a
second process draws them while this one writes the log, for a walk of at least
:data:`FIGURE_WORKER_MIN_S`) and on the ground the ground figures
(``analysis/figures_ground.py``). A Ctrl-C in the loop ends it at that tick: what was simulated
is written, ``metrics.json`` marked ``interrupted``, and :class:`Walked` says so.

:func:`write_walk` is ``exowalk.write_log``: the log and its metrics.json, computed here when
not given. :func:`summary_lines` are the lines ``exowalk simulate`` prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from exowalk.errors import ExowalkError

FIGURE_WORKER_MIN_S = 5.0  # runs this long draw Figs. 7-10 in a second process (figures_tracking.FigureWorker)


def controller_names() -> list[str]:
    """The names ``--controller`` accepts (:func:`exowalk.control.registry.names`)."""
    from exowalk.control.registry import names

    return names()


def write_walk(log, out_dir: str | Path, fmt: str = "csv", metrics: dict | None = None) -> tuple[Path, Path]:
    """Write a walk's log and its ``metrics.json`` into ``out_dir``, as ``exowalk simulate`` does.

    Parameters
    ----------
    log : SimLog
        From :func:`exowalk.simulate`.
    out_dir : str or Path
        Folder (created if missing).
    fmt : {"csv", "parquet", "both"}, default "csv"
        ``log.csv`` (t [s], q [rad], dq [rad/s], qd, dqd, tau, tau_cmd, dist, distd [N m] per
        joint, then the controller's signals), ``log.parquet`` (same columns), or both.
    metrics : dict, optional
        metrics.json's content when the caller has it already (default:
        :func:`exowalk.analysis.metrics.of_log` of ``log``).

    Returns
    -------
    tuple of Path
        The log's path (``log.csv`` unless ``fmt="parquet"``) and metrics.json's (MAE / RMSE
        per joint [deg], Section IV-B).
    """
    from exowalk.analysis.metrics import of_log
    from exowalk.sim.log import write_log

    return write_log(log, out_dir, fmt=fmt, metrics=of_log(log) if metrics is None else metrics)


def write_outputs(log, folder, log_format: str, metrics: dict, figures: str | None, worker=None):
    """The log (:func:`write_walk`) and, when ``figures`` names the run, Figs. 7-10, at the same time.

    With a ``worker`` (:class:`~exowalk.analysis.figures_tracking.FigureWorker`, started before
    the simulation) the figures are drawn in that process while this one writes the log (and
    here, should it fail); without, the log is written in a thread (the numba formatter and the
    file writes release the GIL) while this thread draws them from the columns in memory.
    Returns the log's path."""
    import threading

    from exowalk.sim.log import log_columns

    if figures is None:
        return write_walk(log, folder, fmt=log_format, metrics=metrics)[0]
    from exowalk.analysis.figures_tracking import TRACKING_COLUMNS, tracking_sections

    cols = log_columns(log)
    data = {c: cols[c] for c in TRACKING_COLUMNS}
    if worker is not None:
        worker.send(folder, figures, data, metrics)
        path = write_walk(log, folder, fmt=log_format, metrics=metrics)[0]
        if not worker.wait():
            tracking_sections(folder, figures, data=data, metrics=metrics)
        return path
    result: dict = {}

    def writer() -> None:
        try:
            result["path"] = write_walk(log, folder, fmt=log_format, metrics=metrics)[0]
        except BaseException as err:  # raised again on the main thread
            result["error"] = err

    th = threading.Thread(target=writer, name="exowalk-log-writer")
    th.start()
    try:
        tracking_sections(folder, figures, data=data, metrics=metrics)
    finally:
        th.join()
    if "error" in result:
        raise result["error"]
    return result["path"]


@dataclass
class Prepared:
    """What a walk needs before its first tick (:func:`prepare`).

    Attributes
    ----------
    cfg : ExowalkConfig
    controller : str
    trajectory : JointTrajectory
    ctrl : Controller
    plan : GaitPlan or None
        None on the cached (suspended) path, where the plant needs no plan.
    duration, seed : float or None, int or None
    log_format : str
    """

    cfg: object
    controller: str
    trajectory: object
    ctrl: object
    plan: object
    duration: float | None
    seed: int | None
    log_format: str


def prepare(cfg, controller: str, duration: float | None = None, seed: int | None = None,
            log_format: str = "csv") -> Prepared:
    """Check the arguments and build the plan and the controller (nothing is written).

    Raises
    ------
    ExowalkError
        ``--duration``, ``--seed``, ``--log-format``, ``--controller`` (an unknown name), or a
        configuration the planner refuses.
    """
    from exowalk.io.tables import LOG_FORMATS
    from exowalk.sim.prepare import cacheable, prepared_run
    from exowalk.studies.checks import check_duration, check_seed

    check_duration(duration)
    seed = check_seed(cfg, seed)
    if log_format not in LOG_FORMATS:
        raise ExowalkError("--log-format", f"must be one of {', '.join(LOG_FORMATS)}, got {log_format!r}")
    if cacheable(cfg):  # the suspended plant: plan, controller and D_d from the disk cache when there
        plan = None
        traj, ctrl = prepared_run(cfg, controller)
    else:
        from exowalk.control.registry import make_controller
        from exowalk.planning import plan_gait

        plan = plan_gait(cfg)
        traj = plan.trajectory
        ctrl = make_controller(controller, cfg, traj)
    return Prepared(cfg, controller, traj, ctrl, plan, duration, seed, log_format)


@dataclass
class Walked:
    """A walk that ran (:func:`run`).

    Attributes
    ----------
    log : SimLog
    metrics : dict
        metrics.json's content.
    log_file : Path
    interrupted : bool
        Ctrl-C ended it (the files hold what was simulated).
    """

    log: object
    metrics: dict
    log_file: Path
    interrupted: bool


def run(prep: Prepared, folder: Path, figures: bool = True, progress: bool = True) -> Walked:
    """Walk ``prep`` and write its files into ``folder`` (the module docstring)."""
    from exowalk.analysis.metrics import of_log
    from exowalk.sim.loop import simulate

    cfg = prep.cfg
    worker = None
    if figures and (cfg.gait.duration if prep.duration is None else prep.duration) >= FIGURE_WORKER_MIN_S:
        from exowalk.analysis.figures_tracking import FigureWorker

        try:
            worker = FigureWorker()  # imports matplotlib while the loop runs
        except OSError:  # no interpreter to start: the figures are drawn here
            worker = None
    try:
        log = simulate(cfg, prep.ctrl, prep.trajectory, duration=prep.duration, seed=prep.seed, progress=progress,
                       plan=prep.plan, cache=prep.plan is None)
        m = of_log(log)
        if log.meta.get("interrupted"):  # Ctrl-C: what was simulated, written
            import signal

            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C does not tear the files
            return Walked(log, m, write_outputs(log, folder, prep.log_format, m, None, None), True)
        log_file = write_outputs(log, folder, prep.log_format, m, prep.controller if figures else None, worker)
    finally:
        if worker is not None:
            worker.close()
    if figures and log.ground is not None:
        from exowalk.analysis.figures_ground import ground_figures

        ground_figures(folder, prep.controller, (cfg.body.foot_length, cfg.body.foot_width))
    return Walked(log, m, log_file, False)


def summary_lines(walked: Walked, controller: str) -> list[str]:
    """What ``exowalk simulate`` prints of a walk: speed, clipped ticks, MAE / RMSE per joint,
    the ground's and the wearer's line where the walk has them."""
    from exowalk.studies.ground_walk import ground_summary, wearer_summary

    log, m = walked.log, walked.metrics
    lines = [f"{controller}: {log.duration:.1f} s simulated in {log.wall_s:.2f} s "
             f"({log.realtime_factor:.0f}x real time), {m['saturated_ticks']} joint-ticks clipped by the drive, "
             f"{m['at_limit_ticks']} at the torque limit"]
    lines += [f"  {j}: MAE {v['mae_deg']:.3f} deg  RMSE {v['rmse_deg']:.3f} deg" for j, v in m["joints"].items()]
    if "ground" in m:
        lines.append(ground_summary(m))
    if "wearer" in m:
        lines.append(wearer_summary(m))
    return lines
