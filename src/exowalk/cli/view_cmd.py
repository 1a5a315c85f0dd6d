"""``exowalk view DIR``: MuJoCo's interactive viewer playing a plan or log folder, where a display
exists; without one, one line and exit 2 (:mod:`exowalk.studies.views`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config


@app.command("view")
def view(
    folder: Annotated[Path, typer.Argument(help="A plan folder or a simulate log folder.")],
    speed: Annotated[float, typer.Option("--speed", help="Playback speed.")] = 1.0,
    loop: Annotated[bool, typer.Option("--loop/--once", help="Replay until the window is closed.")] = True,
    config: ConfigOpt = None,
) -> None:
    """Open MuJoCo's viewer on the walk of DIR (needs a display; `exowalk animate` renders headless)."""
    from exowalk.studies.views import view_folder

    view_folder(folder, get_config(config), speed=speed, loop=loop)
