"""The walk on the ground: controllers on the floor with crutches, and its one-line summaries.

:func:`walk_on_ground` walks each controller of ``controllers`` on the ground
(``plant.condition = "ground"``, ``sim/ground.py``) for ``duration`` seconds on seed ``seed``,
each a :class:`~exowalk.studies.walks.Walk` on the walk pool, into ``folder/<name>/``
(``log.csv`` with the ground columns, ``metrics.json`` with its ``ground`` object and, with
``figures``, the PNGs of ``analysis/figures_ground.py``). :func:`best_arc` picks the ARC
variant of a comparison that the report walks on the ground (the lowest mean RMSE over the
joints); :func:`ground_summary` and :func:`wearer_summary` are the lines ``exowalk simulate``
prints of the ``ground`` and ``wearer`` metrics.
"""

from __future__ import annotations

from pathlib import Path


def ground_summary(m: dict) -> str:
    """One line of the ``ground`` metrics: the fall, the crutch load as a share of the weight
    (mean / peak; with the spring's moment counted as force at the shoulders), the CoP inside
    the stance foot (share of single support) and the ticks at the torque limit."""
    g = m["ground"]
    fall = f"FELL at {g['fall_time_s']:.2f} s ({g['fall_reason']})" if g["fell"] else "no fall"
    cop = "-" if g["cop_inside_share"] is None else f"{100 * g['cop_inside_share']:.1f} %"
    cop += " of the plan's single support"
    if g.get("cop_outside_other_loaded_share") is not None:
        cop += f" ({100 * g['cop_outside_other_loaded_share']:.1f} % outside while the other foot is loaded too)"
    if g.get("cop_margin_share") is not None:
        cop += f", >= 5 mm inside the loaded sole {100 * g['cop_margin_share']:.2f} % of the walk's own single support"
    wm = g.get("crutch_load_with_moment_mean_bw")
    moment = ("" if wm is None else f" ({100 * wm:.1f} % / {100 * g['crutch_load_with_moment_peak_bw']:.1f} % "
              f"with its {g['crutch_moment_rms_nm']:.0f} N m RMS moment as force at the shoulders)")
    return (f"ground: {fall}; crutch load mean {100 * g['crutch_load_mean_bw']:.1f} % / peak "
            f"{100 * g['crutch_load_peak_bw']:.1f} % of the weight{moment}; CoP inside the stance foot {cop}; "
            f"torque at the limit on {100 * g['at_limit_share']:.2f} % of ticks")


def wearer_summary(m: dict) -> str:
    """One line of the ``wearer`` metrics: what he gave, within his strength, and the fight."""
    w = m["wearer"]
    peak = max(w["peak_torque_nm"], key=w["peak_torque_nm"].get)
    worst = max(w["fight_share"], key=w["fight_share"].get) if w.get("fight_share") else None
    fight = (f"; he and the exoskeleton oppose each other (both > 5 N m) on {100 * w['fight_share'][worst]:.1f} % "
             f"of ticks at {worst}" if worst else "")
    return (f"wearer ({w['kind']}): peak torque {w['peak_torque_nm'][peak]:.1f} N m at {peak} "
            f"(strength {w['strength_nm'][peak]:.1f}), within his strength on "
            f"{100 * min(w['within_strength_share'].values()):.2f} % of ticks at worst, resisting work "
            f"{sum(w['resisting_work_j'].values()):.0f} J{fight}")


def best_arc(results: dict) -> str:
    """The ARC variant with the lowest mean RMSE over the joints in ``{name: metrics}`` ("arc" if none)."""
    import numpy as np

    arcs = {n: float(np.mean([v["rmse_deg"] for v in m["joints"].values()])) for n, m in results.items()
            if n.startswith("arc")}
    return min(arcs, key=arcs.get) if arcs else "arc"


def ground_requests(cfg, folder, controllers, duration=None, seed=None, figures=True) -> list:
    """The walks of :func:`walk_on_ground`: each controller on ``cfg`` put on the ground."""
    from exowalk.studies.checks import with_plant
    from exowalk.studies.walks import Request, Walk

    cfg = with_plant(cfg, "ground")
    out = []
    for name in controllers:
        sub = str(Path(folder) / name)
        outputs = (("log", sub),) + ((("ground_figures", sub, name),) if figures else ())
        out.append(Request(Walk.of(cfg, name, seed, duration, label=f"{name} on the ground"), outputs))
    return out


def walk_on_ground(cfg, folder, controllers, duration=None, seed=None, echo=print, figures=True,
                   workers: int | None = 0) -> dict:
    """Simulate each controller on the ground into ``folder/<name>/``.

    Parameters
    ----------
    cfg : ExowalkConfig
        The configuration (its ``plant.condition`` is set to ``"ground"``).
    folder : str or Path
        Gets one folder per controller: ``log.csv``, ``metrics.json`` and the ground PNGs.
    controllers : sequence of str
        Names of :func:`exowalk.make_controller`.
    duration : float, optional
        Seconds per walk (default ``gait.duration``).
    seed : int, optional
        Seed of D_d (default ``plant.seed``).
    echo : callable, default print
        Receives a line per walk as it finishes (:func:`ground_summary`).
    figures : bool, default True
        Draw the ground PNGs.
    workers : int, optional
        Processes (default 0: here, one after the other; None: the cores).

    Returns
    -------
    dict
        ``{name: metrics}`` (metrics.json's content, with its ``ground`` object).

    Raises
    ------
    ExowalkError
        A walk that cannot be planned or run (e.g. no plan the drives can execute on the ground).
    """
    from exowalk.studies.walks import metrics_by_controller, run_walks

    requests = ground_requests(cfg, folder, controllers, duration, seed, figures)

    def said(p, r) -> None:
        if r["status"] == "ok":
            echo(f"{p.walk.controller} on the ground: {r['metrics']['duration_s']:.1f} s in {r['loop_s']:.1f} s; "
                 + ground_summary(r["metrics"]))

    return metrics_by_controller(requests, run_walks(requests, workers, on_done=said))
