"""Simulated plant parameters (eq. 14): drive, friction, disturbances, integration."""

from __future__ import annotations

from pydantic import Field, PositiveFloat

from exowalk.config.base import StrictModel


class PlantConfig(StrictModel):
    timestep: PositiveFloat = Field(0.0005, description="MuJoCo integration step [s]")
    seed: int = Field(0, description="seed of the non-periodic disturbance")
