"""``exowalk plan``: the DCM walking plan (Section II) as files and, with ``--figures``, figures.

The figures are opt-in: the files and the multibody ZMP check take about 1.7 s on two busy
cores, the six figures about 2 s more (matplotlib's import, ~60 ms of ticks and text per axes),
beyond the 2 s an interactive command may take. They are drawn from the arrays in memory, not
from the files just written; ``exowalk reproduce`` draws them from the files
(:mod:`exowalk.studies.plan_files`).
"""

from __future__ import annotations

from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, OutOpt, PlantOpt, get_config, out_dir, with_plant


@app.command("plan")
def plan(
    out: OutOpt,
    config: ConfigOpt = None,
    plant: PlantOpt = None,
    figures: Annotated[bool, typer.Option(
        "--figures/--no-figures",
        help="Also draw the PNG figures: Figs. 5-6 (plan_dcm_xy.png, plan_com.png), the ankles, the joints "
        "and, with the ZMP check, its two (about 2 s more; exowalk reproduce draws them too).")] = False,
    zmp_check: Annotated[bool, typer.Option(
        "--zmp-check/--no-zmp-check",
        help="Also compute the ZMP of the plan on the full exoskeleton + wearer model (plan_mbzmp.csv) "
        "and print both ZMP margins.")] = True,
    zmp_every: Annotated[float, typer.Option(
        "--zmp-every", help="Sample spacing of the multibody ZMP check [s].")] = 0.01,
) -> None:
    """Plan the walk: write trajectory.csv, plan.csv, plan.json (and with --figures the figures) into --out."""
    from exowalk.studies import plan_files

    cfg = with_plant(get_config(config), plant)
    plan_files.check_zmp_every(zmp_every)
    p = plan_files.make_plan(cfg)
    d = out_dir(out)  # the arguments and the plan are good: now the folder
    res = plan_files.write_plan_files(cfg, p, d, zmp_check=zmp_check, zmp_every=zmp_every, figures=figures)
    lines, warnings = plan_files.plan_lines(p, res.margins)
    for note in res.notes:
        typer.echo(note)
    for line in lines:
        typer.echo(line)
    for w in warnings:
        typer.echo(w, err=True)
    typer.echo(f"wrote {', '.join(res.names)} in {d}")
