"""A walk shown: rendered headless into a GIF/MP4 (``exowalk animate``) or played in MuJoCo's
viewer (``exowalk view``), from a plan folder or a log folder (:mod:`exowalk.analysis.animation`).

:func:`animate_folder` renders and, for a plan folder, compares the model's ankles at the first
frame with ``plan.csv``'s: more than 1 mm apart means the plan was made with another
configuration (a warning line). :func:`view_folder` needs a display (``DISPLAY`` /
``WAYLAND_DISPLAY`` on Linux; always on macOS and Windows) and a window system (GLFW); without
either it is one line naming what is missing and how to render headless instead. The viewer
replays the folder's frames at 60 fps (``speed`` x real time), following the pelvis.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from exowalk.errors import ExowalkError

ANKLE_GAP_M = 1e-3  # the model's ankles this far from plan.csv's: another configuration's plan
VIEW_FPS = 60.0


def parse_size(size: str) -> tuple[int, int]:
    """``--size WIDTHxHEIGHT`` in pixels."""
    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ExowalkError("--size", f"must read WIDTHxHEIGHT in pixels, e.g. 480x360, got {size!r}") from None
    return w, h


def animate_folder(folder: Path, out: Path, cfg=None, fps: float = 15.0, speed: float = 1.0, renderer: str = "auto",
                   size: str = "480x360", start: float | None = None,
                   end: float | None = None) -> tuple[dict, list[str]]:
    """Render ``folder`` to ``out``: (``animate``'s result, warning lines)."""
    import numpy as np

    from exowalk.analysis.animation import animate as render

    w, h = parse_size(size)
    folder = Path(folder)
    if not folder.is_dir():
        raise ExowalkError("DIR", f"{folder} is not a folder")
    res = render(folder, out, cfg=cfg, fps=fps, speed=speed, renderer=renderer.lower(), width=w, height=h,
                 start=start, end=end)
    warnings = []
    s = res["scene"]
    if s.source == "plan":
        import pandas as pd

        plan = pd.read_csv(folder / "plan.csv")
        k = int(s.rows[0])
        cols = ["lankle_x", "lankle_y", "lankle_z", "rankle_x", "rankle_y", "rankle_z"]
        want = plan[cols].to_numpy()[k].reshape(2, 3)
        gap = float(np.abs(s.ankles[0] - want).max())
        if gap > ANKLE_GAP_M:
            warnings.append(f"warning: the model's ankles sit {gap * 1e3:.1f} mm from plan.csv's; "
                            "was the plan made with another --config?")
    return res, warnings


def has_display() -> bool:
    """A display to open a window on: always on macOS/Windows, DISPLAY or WAYLAND_DISPLAY on Linux."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view_folder(folder: Path, cfg, speed: float = 1.0, loop: bool = True) -> None:
    """Open MuJoCo's viewer on the walk of ``folder`` until the window is closed (the module docstring)."""
    folder = Path(folder)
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

    scene = build_scene(folder, cfg, fps=VIEW_FPS, speed=speed)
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
                time.sleep(max(0.0, 1.0 / VIEW_FPS - (time.perf_counter() - t0)))
            if not loop:
                break
