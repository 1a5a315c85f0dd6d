"""Controller parameters (Section IV); gains listed in joint order lhp, lkp, rhp, rkp, rhr, lhr."""

from __future__ import annotations

from pydantic import Field, field_validator

from exowalk.config.base import StrictModel
from exowalk.joints import N_JOINTS


def _six_positive(name: str, v: list[float]) -> list[float]:
    if len(v) != N_JOINTS:
        raise ValueError(f"{name} needs {N_JOINTS} values (one per joint), got {len(v)}")
    if any(not (x > 0.0) or x != x or x == float("inf") for x in v):
        raise ValueError(f"{name} must be positive and finite (positive definite), got {v}")
    return [float(x) for x in v]


class PDConfig(StrictModel):
    """tau = -K_cp e - K_cd de (Section IV-B)."""

    K_cp: list[float] = Field(default_factory=lambda: [250.0, 80.0, 250.0, 60.0, 250.0, 250.0])
    K_cd: list[float] = Field(default_factory=lambda: [0.5, 0.6, 0.5, 0.2, 1.0, 1.0])

    @field_validator("K_cp", "K_cd")
    @classmethod
    def _check(cls, v: list[float], info) -> list[float]:
        return _six_positive(info.field_name, v)


class ControlConfig(StrictModel):
    rate_hz: float = Field(1000.0, gt=0, description="controller rate [Hz] (1 ms in the paper)")
    pd: PDConfig = Field(default_factory=PDConfig)
