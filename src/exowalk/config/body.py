"""Wearer and exoskeleton geometry: the one source read by the planner and the model.

Defaults: a 178 cm, 73 kg man (Section IV); segment lengths from de Leva 1996 scaled to
his height (shared/reference-data.md); foot 0.275 x 0.125 m and the paper's
"length of the hip" 0.485 m (see docs/interpretation.md for how it is read).
"""

from __future__ import annotations

from pydantic import Field, PositiveFloat

from exowalk.config.base import StrictModel


class BodyConfig(StrictModel):
    height: PositiveFloat = Field(1.78, description="wearer height [m]")
    mass: PositiveFloat = Field(73.0, description="wearer body mass [kg]")
    thigh_length: PositiveFloat = Field(0.432, description="hip-to-knee joint distance [m]")
    shank_length: PositiveFloat = Field(0.444, description="knee-to-ankle joint distance [m]")
    ankle_height: PositiveFloat = Field(0.08, description="ankle joint above the sole [m]")
    hip_width: PositiveFloat = Field(
        0.485, description="the paper's 'length of the hip' [m] (see docs/interpretation.md)"
    )
    hip_spacing: PositiveFloat = Field(
        0.20,
        description="lateral distance between the two hip-joint centres (the legs' kinematic "
        "lines; the feet stand under them) [m]; hip_width is the frame's outer width",
    )
    foot_length: PositiveFloat = Field(0.275, description="support-polygon length [m]")
    foot_width: PositiveFloat = Field(0.125, description="support-polygon width [m]")
    hat_com_height: PositiveFloat | None = Field(
        None,
        description="head-arms-trunk COM above the hip axis [m], for the multibody ZMP check; "
        "default: de Leva 1996 (0.370 m for 1.78 m, exowalk.model.upper_body)",
    )
