"""``exowalk plan``: the DCM walking plan (Section II) as files and figures."""

from __future__ import annotations

from typing import Annotated

import typer

from exowalk.cli import app
from exowalk.cli.common import ConfigOpt, OutOpt, get_config, out_dir


@app.command("plan")
def plan(
    out: OutOpt,
    config: ConfigOpt = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Also draw the PNG figures.")] = True,
) -> None:
    """Plan the walk: write trajectory.csv, plan.csv, plan.json (and the figures) into --out."""
    from exowalk.planning import plan_gait, write_plan

    cfg = get_config(config)
    d = out_dir(out)
    p = plan_gait(cfg)
    write_plan(p, d)
    names = ["trajectory.csv", "plan.csv", "plan.json"]
    if figures:
        from exowalk.analysis.figures_plan import plan_sections

        for s in plan_sections(d):
            names += [f.path for f in s.figures]
    m = p.meta
    typer.echo(
        f"planned {m['duration_s']:g} s: period {m['period_s']:g} s from {m['periodic_start_s']:g} s, "
        f"{len(m['footsteps'])} steps, pelvis at {m['geometry']['pelvis_height']:.3f} m"
    )
    rng = ", ".join(
        f"{j} [{r['min_deg']:.1f}, {r['max_deg']:.1f}]" for j, r in m["joint_ranges"].items()
    )
    typer.echo(f"joint ranges (deg): {rng}")
    typer.echo(f"wrote {', '.join(names)} in {d}")
