"""``exowalk view DIR``: MuJoCo's interactive viewer playing a plan or log folder, where a display
exists; without one, one line and exit 2."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.errors import ExowalkError


def has_display() -> bool:
    """A display to open a window on: always on macOS/Windows, DISPLAY or WAYLAND_DISPLAY on Linux."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@app.command("view")
def view(
    folder: Annotated[Path, typer.Argument(help="A plan folder or a simulate log folder.")],
    speed: Annotated[float, typer.Option("--speed", help="Playback speed.")] = 1.0,
    loop: Annotated[bool, typer.Option("--loop/--once", help="Replay until the window is closed.")] = True,
    config: ConfigOpt = None,
) -> None:
    """Open MuJoCo's viewer on the walk of DIR (needs a display; `exowalk animate` renders headless)."""
    if not folder.is_dir():
        raise ExowalkError("DIR", f"{folder} is not a folder")
    if not has_display():
        raise ExowalkError("view", "no display here (DISPLAY / WAYLAND_DISPLAY unset); render headless with "
                                   f"`exowalk animate {folder} --out walk.gif`")
    import warnings

    import glfw

    with warnings.catch_warnings():  # glfw warns, then MuJoCo's viewer would exit 1: say it in one line
        warnings.simplefilter("ignore")
        window_system = glfw.init()
    if not window_system:
        shown = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "the display"
        raise ExowalkError("view", f"cannot open a window on {shown} (GLFW does not start); render headless with "
                                   f"`exowalk animate {folder} --out walk.gif`")
    import mujoco
    import mujoco.viewer

    from exowalk.analysis.animation import build_scene, pose, view_model

    cfg = get_config(config)
    fps = 60.0
    scene = build_scene(folder, cfg, fps=fps, speed=speed)
    m, qadr, root = view_model(cfg)
    d = mujoco.MjData(m)
    pose(m, d, qadr, root, scene.pelvis[0], scene.q[0])
    try:
        handle = mujoco.viewer.launch_passive(m, d)
    except Exception as err:  # noqa: BLE001 - no usable OpenGL window
        raise ExowalkError("view", f"cannot open MuJoCo's viewer here ({err}); use `exowalk animate`") from None
    with handle as v:
        while v.is_running():
            for k in range(len(scene.t)):
                if not v.is_running():
                    break
                t0 = time.perf_counter()
                pose(m, d, qadr, root, scene.pelvis[k], scene.q[k])
                v.cam.lookat[:] = [scene.pelvis[k, 0], scene.pelvis[k, 1], 0.55]
                v.sync()
                time.sleep(max(0.0, 1.0 / fps - (time.perf_counter() - t0)))
            if not loop:
                break
