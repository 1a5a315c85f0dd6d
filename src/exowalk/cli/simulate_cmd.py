"""``exowalk simulate``: one closed-loop run on the simulated exoskeleton -> log.csv, metrics.json, Figs. 7-10."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from exowalk.cli import app
from exowalk.cli.common import ConfigOpt, DurationOpt, OutOpt, SeedOpt, check_duration, get_config, out_dir


@app.command("simulate")
def simulate(
    out: OutOpt,
    controller: Annotated[str, typer.Option("--controller", help="pd, arc, arc-partial, arc-noobserver, rbf, arc-rlc, arc-phase, arc-rlc-phase.")] = "pd",
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write Figs. 7-10 as PNG.")] = True,
    log_format: Annotated[str, typer.Option("--log-format", help="csv (log.csv), parquet (log.parquet, same columns) or both.")] = "csv",
    config: ConfigOpt = None,
) -> None:
    """Track the planned gait with a controller on the simulated exoskeleton + wearer."""
    from exowalk.control.registry import make_controller
    from exowalk.errors import ExowalkError
    from exowalk.io.tables import LOG_FORMATS
    from exowalk.planning import plan_gait
    from exowalk.sim.log import write_log
    from exowalk.sim.loop import simulate as run

    cfg = get_config(config)
    check_duration(duration)
    if log_format not in LOG_FORMATS:
        raise ExowalkError("--log-format", f"must be one of {', '.join(LOG_FORMATS)}, got {log_format!r}")
    folder = out_dir(out)
    traj = plan_gait(cfg).trajectory
    ctrl = make_controller(controller, cfg, traj)
    log = run(cfg, ctrl, traj, duration=duration, seed=seed, progress=True)
    log_file, _ = write_log(log, folder, fmt=log_format)
    if figures:
        from exowalk.analysis.figures_tracking import tracking_sections

        tracking_sections(folder, controller)
    m = log.metrics()
    typer.echo(f"{controller}: {log.duration:.1f} s simulated in {log.wall_s:.2f} s "
               f"({log.realtime_factor:.0f}x real time), {m['saturated_ticks']} joint-ticks clipped by the drive, "
               f"{m['at_limit_ticks']} at the torque limit")
    for j, v in m["joints"].items():
        typer.echo(f"  {j}: MAE {v['mae_deg']:.3f} deg  RMSE {v['rmse_deg']:.3f} deg")
    typer.echo(f"wrote {log_file}, {folder / 'metrics.json'}")
