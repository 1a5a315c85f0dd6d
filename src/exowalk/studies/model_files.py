"""The simulated exoskeleton + wearer as a model file: what ``exowalk model export`` writes.

Built-in model: the one description (``model.describe``) written as MJCF (``model.to_mjcf``,
with the configured timestep and integrator) or URDF (``model.to_urdf``). A user's model
(``plant.user_model``): copied when the format is its own; a URDF asked for as MJCF is the
model as the simulator compiles it (signs applied, the drive's armature: ``model.user.user_mjcf``,
after ``plant_model`` validated its joint map and masses); an MJCF cannot become a URDF.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from exowalk.errors import ExowalkError

FORMATS = ("mjcf", "urdf")


def export_model(cfg, fmt: str, out: Path) -> Path:
    """Write the model of ``cfg`` as ``fmt`` (mjcf or urdf) to ``out`` (its folder is created)."""
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise ExowalkError("--format", f"{fmt!r} is not one of 'mjcf', 'urdf'")
    out = Path(out)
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
            return out
        if fmt != "mjcf":
            raise ExowalkError("--format", "a user MJCF model cannot be exported as URDF")
        from exowalk.model import plant_model
        from exowalk.model.user import user_mjcf

        plant_model(cfg)  # validates the joint map and masses, compiles the URDF
        text = user_mjcf(cfg)
    else:
        from exowalk.model import describe, to_mjcf, to_urdf

        desc = describe(cfg)
        text = to_mjcf(desc, cfg.plant.timestep, cfg.plant.integrator) if fmt == "mjcf" else to_urdf(desc)
    try:
        out.write_text(text)
    except OSError as err:
        raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
    return out
