"""``exowalk animate DIR --out walk.gif|walk.mp4``: the walk of a plan or log folder, rendered
headless (:mod:`exowalk.studies.views`, :mod:`exowalk.analysis.animation`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config


@app.command("animate")
def animate(
    folder: Annotated[Path, typer.Argument(
        help="A plan folder (trajectory.csv, plan.csv, plan.json) or a simulate log folder.")],
    out: Annotated[Path, typer.Option("--out", help="walk.gif (Pillow) or walk.mp4 (needs ffmpeg).")],
    fps: Annotated[float, typer.Option("--fps", help="Frames per second of the animation.")] = 15.0,
    speed: Annotated[float, typer.Option("--speed", help="Playback speed (2 = twice real time).")] = 1.0,
    start: Annotated[float | None, typer.Option("--start", help="First second to show.", show_default=False)] = None,
    end: Annotated[float | None, typer.Option("--end", help="Last second to show.", show_default=False)] = None,
    renderer: Annotated[str, typer.Option(
        "--renderer", help="auto (MuJoCo offscreen if OpenGL works, else matplotlib), mujoco or matplotlib.")] = "auto",
    size: Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT in pixels.")] = "480x360",
    config: ConfigOpt = None,
) -> None:
    """Animate the exoskeleton + wearer with its feet, COM, DCM and ZMP (and ground forces on the ground plant)."""
    from exowalk.studies.views import animate_folder

    res, warnings = animate_folder(folder, out, cfg=get_config(config), fps=fps, speed=speed, renderer=renderer,
                                   size=size, start=start, end=end)
    for w in warnings:
        typer.echo(w, err=True)
    s = res["scene"]
    typer.echo(f"wrote {out}: {res['frames']} frames at {fps:g} fps ({res['renderer']}), "
               f"t = {s.t[0]:.2f}..{s.t[-1]:.2f} s")
