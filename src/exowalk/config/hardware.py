"""Real-time loop and joint-bus parameters."""

from __future__ import annotations

from pydantic import Field, PositiveFloat

from exowalk.config.base import StrictModel


class HardwareConfig(StrictModel):
    period: PositiveFloat = Field(0.001, description="loop period [s]")
