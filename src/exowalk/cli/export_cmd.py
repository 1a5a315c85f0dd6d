"""``exowalk export DIR --format mcap|rosbag2 --out FILE``: a folder as ROS 2 messages (Foxglove,
ros2 bag); the topics are listed in :mod:`exowalk.io.ros`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app


@app.command("export")
def export(
    folder: Annotated[Path, typer.Argument(help="A simulate/run folder (log.csv or log.parquet) or a plan folder.")],
    out: Annotated[Path, typer.Option("--out", help="File (mcap) or folder (rosbag2) to write.")],
    fmt: Annotated[str, typer.Option(
        "--format", help="mcap (one file, Foxglove) or rosbag2 (a bag folder, sqlite3).")] = "mcap",
) -> None:
    """Write the log, the plan and the safety events of DIR as ROS 2 messages."""
    from exowalk.io.ros import export as write

    counts = write(folder, out, fmt.lower())
    typer.echo(f"wrote {out} ({fmt}): " + ", ".join(f"{t} {n}" for t, n in counts.items()))
