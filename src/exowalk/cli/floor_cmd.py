"""``exowalk floor``: the paper's experiment on the floor, a person walking in the exoskeleton.

Walks the healthy wearer (his own torque, at most half of his walk's) 50 s on the floor with
``pd``, ``pd-matched`` and the default ``arc`` on each seed, the ARC on the contact phase and on
the clock with his stride variability at 3 %, and a passive and a hemiparetic wearer at three
crutch supports, on a process pool (:mod:`exowalk.studies.floor`); prints issue 17's targets.
"""

from __future__ import annotations

from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, DurationOpt, OutOpt, check_duration, get_config, out_dir, seed_list


@app.command("floor")
def floor(
    out: OutOpt,
    seeds: Annotated[str, typer.Option("--seeds", help="Seeds of D_d and of his stride noise (comma list).")]
    = "0,1,2",
    controllers: Annotated[str, typer.Option(
        "--controllers", help="Controllers of the main part (pd-matched is what the ARC is judged against).")]
    = "pd,pd-matched,arc",
    workers: Annotated[int | None, typer.Option("--workers", help="Processes (default: the cores).")] = None,
    duration: DurationOpt = None,
    config: ConfigOpt = None,
) -> None:
    """The person walking in the exoskeleton on the floor: floor.csv, floor_targets.csv, floor.json."""
    from exowalk.errors import ExowalkError
    from exowalk.studies.sweeps import parse_controllers

    check_duration(duration)
    cfg = get_config(config)
    seeds_ = seed_list(cfg, seeds)
    ctrls = parse_controllers(controllers)
    if workers is not None and workers < 1:
        raise ExowalkError("--workers", f"must be >= 1, got {workers}")
    from exowalk.studies.floor import floor_jobs, run_floor

    floor_jobs(cfg, ctrls, seeds_, duration)  # every walk's config checked first
    folder = out_dir(out)
    res = run_floor(cfg, folder, ctrls, seeds_, duration, workers=workers, echo=typer.echo)
    typer.echo(floor_summary(res))
    typer.echo(f"wrote {folder / 'floor.csv'}, floor_targets.csv, floor_phase.csv, floor_wearers.csv, floor.json")


def floor_summary(res: dict) -> str:
    """Issue 17's targets as a few lines (worst seed per controller)."""
    lines = ["target (worst seed)".ljust(58) + "".join(c.rjust(14) for c in res["controllers"])]
    by = {}
    for t in res["targets"]:
        by.setdefault(t["target"], {})[t["controller"]] = t
    for target, per in by.items():
        cells = []
        for c in res["controllers"]:
            t = per.get(c)
            if t is None:
                cells.append("".rjust(14))
                continue
            v = t["value"]
            txt = "-" if v is None else (f"{v:d}" if isinstance(v, int) else f"{v:.3g}")
            mark = {True: " ok", False: " NO", None: "  -"}[t["met"]]
            cells.append((txt + mark).rjust(14))
        lines.append(target[:57].ljust(58) + "".join(cells))
    for p in res["phase"]:
        lines.append(f"CV {100 * res['variability']:g} % arc, {p['phase']} phase: pitch RMSE mean "
                     f"{p['pitch_rmse_mean_deg']:.2f} deg (worst {p['pitch_rmse_worst_deg']:.2f}), "
                     f"{p['falls']} of {p['walks']} fell" + (f"; beats the clock: {p['beats_clock']}"
                                                             if "beats_clock" in p else ""))
    for w in res["wearers"]:
        lines.append(f"{w['wearer']} arc at {100 * w['support']:g} % support: "
                     + (f"FELL at {w['fall_time_s']:.1f} s" if w["fell"] else "walks")
                     + f", crutch {100 * w['crutch_mean_bw']:.1f} % mean"
                     + (" (the least support that walks)" if w["least_support_that_walks"] else ""))
    return "\n".join(lines)
