"""``exowalk model export``: the simulated exoskeleton + wearer as MJCF or URDF."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.errors import ExowalkError

model_app = typer.Typer(help="The simulated exoskeleton model.", no_args_is_help=True)
app.add_typer(model_app, name="model")


@model_app.command("export")
def export(
    fmt: Annotated[str, typer.Option("--format", help="mjcf or urdf.")],
    out: Annotated[Path, typer.Option("--out", help="File to write.")],
    config: ConfigOpt = None,
) -> None:
    """Write the model the simulator uses (built from the one description) to FILE."""
    fmt = fmt.lower()
    if fmt not in ("mjcf", "urdf"):
        raise typer.BadParameter(f"{fmt!r} is not one of 'mjcf', 'urdf'", param_hint="--format")
    cfg = get_config(config)
    if out.parent and not out.parent.exists():
        try:
            out.parent.mkdir(parents=True)
        except OSError as err:
            raise ExowalkError("--out", f"cannot create {out.parent}: {err.strerror}") from None
    user = cfg.plant.user_model
    if user is not None:
        src = Path(user.path)
        kind = "urdf" if src.suffix.lower() == ".urdf" else "mjcf"
        if kind == fmt:
            shutil.copyfile(src, out)
        elif fmt == "mjcf":
            from exowalk.model import plant_model
            from exowalk.model.user import user_mjcf

            plant_model(cfg)  # validates the joint map and masses, compiles the URDF
            try:  # the model as the simulator compiles it: signs applied, the drive's armature
                out.write_text(user_mjcf(cfg))
            except OSError as err:
                raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
        else:
            raise ExowalkError("--format", "a user MJCF model cannot be exported as URDF")
    else:
        from exowalk.model import describe, to_mjcf, to_urdf

        desc = describe(cfg)
        text = to_mjcf(desc, cfg.plant.timestep, cfg.plant.integrator) if fmt == "mjcf" else to_urdf(desc)
        try:
            out.write_text(text)
        except OSError as err:
            raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
    typer.echo(f"wrote {out}")
