"""``exowalk model export``: the simulated exoskeleton + wearer as MJCF or URDF (:mod:`exowalk.studies.model_files`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config

model_app = typer.Typer(help="The simulated exoskeleton model.", no_args_is_help=True)
app.add_typer(model_app, name="model")


@model_app.command("export")
def export(
    fmt: Annotated[str, typer.Option("--format", help="mjcf or urdf.")],
    out: Annotated[Path, typer.Option("--out", help="File to write.")],
    config: ConfigOpt = None,
) -> None:
    """Write the model the simulator uses (built from the one description) to FILE."""
    from exowalk.studies.model_files import FORMATS, export_model

    if fmt.lower() not in FORMATS:
        raise typer.BadParameter(f"{fmt!r} is not one of 'mjcf', 'urdf'", param_hint="--format")
    typer.echo(f"wrote {export_model(get_config(config), fmt, out)}")
