"""Controller parameters (Section IV); gains listed in joint order lhp, lkp, rhp, rkp, rhr, lhr."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, PositiveFloat, PositiveInt, field_validator, model_validator

from exowalk.config.base import StrictModel, each
from exowalk.joints import N_JOINTS


def _six_positive(name: str, v: list[float]) -> list[float]:
    if len(v) != N_JOINTS:
        raise ValueError(f"{name} needs {N_JOINTS} values (one per joint), got {len(v)}")
    if any(not (x > 0.0) or x != x or x == float("inf") for x in v):
        raise ValueError(f"{name} must be positive and finite (positive definite), got {v}")
    return [float(x) for x in v]


class PDConfig(StrictModel):
    """tau = -K_cp e - K_cd de (Section IV-B)."""

    K_cp: list[float] = Field(default_factory=lambda: [250.0, 80.0, 250.0, 60.0, 250.0, 250.0],
                              json_schema_extra=each(gt=0.0))
    K_cd: list[float] = Field(default_factory=lambda: [0.5, 0.6, 0.5, 0.2, 1.0, 1.0], json_schema_extra=each(gt=0.0))

    @field_validator("K_cp", "K_cd")
    @classmethod
    def _check(cls, v: list[float], info) -> list[float]:
        return _six_positive(info.field_name, v)


def _finite_positive(name: str, v: float) -> float:
    if not (v > 0.0) or v != v or v == float("inf"):
        raise ValueError(f"{name} must be positive and finite, got {v}")
    return float(v)


class ARCConfig(StrictModel):
    """Adaptive repetitive controller (Sections III-B to III-D, gains of Section IV-A).

    z = Lambda e + de (19); tau1 = -alpha^-1 kappa z - beta_hat^T w(x) (48);
    tau2 = -phi_hat^T s(x) (34) with laws (35) / (49); observer (51)-(55) with K_d;
    tau = tau1 + tau2 - Q2_hat (56), clipped to +-torque_limit.
    """

    Lambda: list[float] = Field(default_factory=lambda: [420.0, 500.0, 420.0, 550.0, 400.0, 400.0],
                                json_schema_extra=each(gt=0.0))
    kappa: list[float] = Field(default_factory=lambda: [0.05, 0.02, 0.05, 0.02, 0.1, 0.1],
                               json_schema_extra=each(gt=0.0))
    alpha: list[float] = Field(default_factory=lambda: [0.1] * 6, json_schema_extra=each(gt=0.0))
    Gamma: list[float] = Field(default_factory=lambda: [2.2] * 6, json_schema_extra=each(gt=0.0))
    K_d: list[float] = Field(default_factory=lambda: [0.0025] * 6, description="observer gain (51)",
                             json_schema_extra=each(gt=0.0))
    Phi: PositiveFloat = Field(5.0, description="RBF adaptation gain, Phi_i = Phi I (50)")
    rho: PositiveFloat = Field(
        0.1, description="sigma-modification of (50); not given by the paper (docs/interpretation.md)"
    )
    nodes: PositiveInt = Field(256, description="RBF nodes l")
    variance: PositiveFloat = Field(10.0, description="Gaussian variance: w = exp(-|x-c|^2 / (2 var))")
    beta0: float = Field(1e-6, description="initial value of every RBF weight")
    phi_min: float = Field(-1.0, description="lower bound of phi_hat (49)")
    phi_max: float = Field(1.0, description="upper bound of phi_hat (49)")
    s_signal: Literal["time", "z"] = Field(
        "time", description="argument of s(x) = x/(1+|x|): run time t (paper's s(x(t)) = t/(1+|t|)) or z_i"
    )
    ddq_source: Literal["filtered", "reference"] = Field(
        "filtered", description="RBF input ddq: low-passed difference of dq, or the reference ddq_d"
    )
    ddq_cutoff_hz: PositiveFloat = Field(20.0, description="cut-off of the ddq low-pass [Hz]")
    torque_limit: list[float] | None = Field(
        None, description="|tau| limit per joint [N m]; default: the plant's drive limit, if it has one",
        json_schema_extra=each(gt=0.0),
    )
    memory: Literal["time", "phase"] = Field(
        "time", description="index of the repetitive memory phi_hat(t - T): controller tick since the "
        "periodic start (the paper) or gait phase of the reference (survives a change of walking speed)"
    )
    phase_bins: int | None = Field(
        None, ge=2, description="bins of the phase memory per gait cycle (>= 2); default round(T / dt)"
    )

    @field_validator("phase_bins")
    @classmethod
    def _check_bins(cls, v: int | None) -> int | None:
        if v is not None and v < 2:
            raise ValueError(f"phase_bins must be at least 2, got {v}")
        return v

    @field_validator("Lambda", "kappa", "alpha", "Gamma", "K_d")
    @classmethod
    def _check_gains(cls, v: list[float], info) -> list[float]:
        return _six_positive(info.field_name, v)

    @field_validator("torque_limit")
    @classmethod
    def _check_limit(cls, v: list[float] | None, info) -> list[float] | None:
        return None if v is None else _six_positive(info.field_name, v)

    @field_validator("Phi", "rho", "variance")
    @classmethod
    def _check_scalar(cls, v: float, info) -> float:
        return _finite_positive(info.field_name, v)

    @field_validator("beta0", "phi_min", "phi_max")
    @classmethod
    def _check_finite(cls, v: float, info) -> float:
        if v != v or abs(v) == float("inf"):
            raise ValueError(f"{info.field_name} must be finite, got {v}")
        return float(v)

    @model_validator(mode="after")
    def _bounds(self) -> "ARCConfig":
        if not self.phi_min < self.phi_max:
            raise ValueError(f"phi_min ({self.phi_min}) must be below phi_max ({self.phi_max})")
        return self


class ControlConfig(StrictModel):
    rate_hz: float = Field(1000.0, gt=0, description="controller rate [Hz] (1 ms in the paper)")
    output_scale: float = Field(
        1.0, gt=0, allow_inf_nan=False,
        description="joint torque [N m] per unit of controller output. 1: the controllers' tau is "
        "the joint torque (the default). ratio x efficiency (128 for the default drive) reads the "
        "paper's tau as a motor-side torque (see docs/interpretation.md, 'An experiment on units')",
    )
    pd: PDConfig = Field(default_factory=PDConfig)
    arc: ARCConfig = Field(default_factory=ARCConfig)
