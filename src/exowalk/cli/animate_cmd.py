"""``exowalk animate DIR --out walk.gif|walk.mp4``: the walk of a plan or log folder, rendered
headless (:mod:`exowalk.analysis.animation`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.errors import ExowalkError


def parse_size(size: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ExowalkError("--size", f"must read WIDTHxHEIGHT in pixels, e.g. 480x360, got {size!r}") from None
    return w, h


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
    import numpy as np

    from exowalk.analysis.animation import animate as render

    w, h = parse_size(size)
    if not folder.is_dir():
        raise ExowalkError("DIR", f"{folder} is not a folder")
    res = render(folder, out, cfg=get_config(config), fps=fps, speed=speed, renderer=renderer.lower(), width=w,
                 height=h, start=start, end=end)
    s = res["scene"]
    if s.source == "plan":
        import pandas as pd

        plan = pd.read_csv(folder / "plan.csv")
        k = int(s.rows[0])
        cols = ["lankle_x", "lankle_y", "lankle_z", "rankle_x", "rankle_y", "rankle_z"]
        want = plan[cols].to_numpy()[k].reshape(2, 3)
        gap = float(np.abs(s.ankles[0] - want).max())
        if gap > 1e-3:
            typer.echo(f"warning: the model's ankles sit {gap * 1e3:.1f} mm from plan.csv's; "
                       "was the plan made with another --config?", err=True)
    typer.echo(f"wrote {out}: {res['frames']} frames at {fps:g} fps ({res['renderer']}), "
               f"t = {s.t[0]:.2f}..{s.t[-1]:.2f} s")
