"""``exowalk ground-sweep``: what the walk on the ground takes, measured.

Walks each controller on the ground at every point of a grid of crutch weight support shares
(``--support``) and step lengths (``--step``, the stride ``gait.step.L_S``; the initial step is
half of it), optionally of hip roll drives (``--hip-roll-torque``, the torque limit of both hip
roll joints [N m]) and heel lifts (``--heel-lift``, ``gait.heel_lift`` [m]), and judges issue
9's targets at each point (:mod:`exowalk.sweep.ground`). Writes ``--out DIR/ground_sweep.csv``
(one row per point and controller) and ``what_it_takes.csv`` (for each controller and target,
the least support, then the weakest hip roll drive, the least heel lift and the longest step,
that meets it; or the best point, when none does), prints the second as a table and draws
``ground_sweep.png`` (:func:`~exowalk.analysis.figures_ground.sweep_figure`; ``--no-figures``
skips it). Exit status 1 when a point failed to run (its row says why), 2 on a bad argument.
"""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from exowalk.cli.app import app
from exowalk.cli.common import (
    ConfigOpt,
    DurationOpt,
    OutOpt,
    SeedOpt,
    check_duration,
    check_seed,
    get_config,
    out_dir,
    seed_list,
)
from exowalk.errors import ExowalkError


def _seed_list(text: str, seed: int | None, cfg) -> tuple[int, ...]:
    """``--seeds 0,1,2``: each a ``plant.seed`` (the config's range), repeats dropped."""
    if seed is not None:
        raise ExowalkError("--seeds", "give --seed or --seeds, not both")
    return seed_list(cfg, text)


@app.command("ground-sweep")
def ground_sweep_cmd(
    out: OutOpt,
    support: Annotated[Optional[str], typer.Option(
        "--support", help="Crutch weight support shares, e.g. 0,0.3,0.6 (default 0,0.3,0.5,0.6,0.7).")] = None,
    step: Annotated[Optional[str], typer.Option(
        "--step", help="Stride lengths gait.step.L_S [m], e.g. 0.66,0.4 (default 0.66,0.5,0.4).")] = None,
    hip_roll_torque: Annotated[Optional[str], typer.Option(
        "--hip-roll-torque", help="Torque limits of both hip roll drives [N m] or multiples of the "
        "drive's, e.g. 1x,1.5x,2x (default: the drive's, not swept).")] = None,
    heel_lift: Annotated[Optional[str], typer.Option(
        "--heel-lift", help="gait.heel_lift values [m], e.g. 0,0.05 (default: the config's, not swept).")] = None,
    controllers: Annotated[str, typer.Option("--controllers", help="Comma-separated names.")] = "pd,arc",
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    seeds: Annotated[Optional[str], typer.Option(
        "--seeds", help="Walk every point on each of these seeds of D_d, e.g. 0,1,2: a target is met only "
        "on every seed (default: one walk, --seed).")] = None,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", help="Worker processes (default: the CPU count).")] = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write ground_sweep.png.")] = True,
    config: ConfigOpt = None,
) -> None:
    """What the walk on the ground takes: the targets judged over crutch support x step length."""
    from rich.console import Console
    from rich.table import Table

    from exowalk.studies import sweeps

    cfg = get_config(config)
    check_duration(duration)
    seed = check_seed(cfg, seed)
    default_shares, default_steps = sweeps.ground_grid_defaults()
    shares = sweeps.floats(support, default_shares, "--support", 0.0, 1.0)
    steps = sweeps.floats(step, default_steps, "--step", 0.05, 2.0)
    hip_rolls = sweeps.hip_rolls(hip_roll_torque, cfg)
    heels = None if heel_lift is None else sweeps.floats(heel_lift, (), "--heel-lift", 0.0, 0.2)
    seed_list = None if seeds is None else _seed_list(seeds, seed, cfg)
    names_ = sweeps.parse_controllers(controllers)
    sweeps.check_workers(workers)
    folder = out_dir(out)
    rows = sweeps.run_ground_sweep(cfg, folder, names_, shares, steps, extra_points=(), duration=duration, seed=seed,
                                   workers=workers, echo=typer.echo, hip_roll_limits=hip_rolls,
                                   heel_lifts=heels, seeds=seed_list)
    table = Table(title="What the walk on the ground takes (least support, then the weakest hip roll drive, "
                  "the least heel lift, the longest step)")
    for col in ("controller", "target", "met", "at", "value"):
        table.add_column(col)
    takes = sweeps.takes_table(folder)
    for r in takes:
        table.add_row(*r)
    if takes:
        Console(width=110).print(table)
    else:
        typer.echo("no walk of the sweep ran: nothing to judge (ground_sweep.csv says why)", err=True)
    wrote = list(sweeps.ground_files(folder))
    if figures and takes:
        wrote.append(sweeps.ground_sweep_figure(folder))
    typer.echo("wrote " + ", ".join(str(p) for p in wrote))
    if any(r.get("status") != "ok" for r in rows):
        raise typer.Exit(1)
