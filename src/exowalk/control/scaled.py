"""A controller whose output is in other units than the joint torque: ``tau = scale * u``.

The paper's gains (M_d = 0.001 kg m^2, K_cd = 0.5 N m s/rad) fit a plant far lighter than a
leg in SI units; read as a *motor-side* torque, a controller output ``u`` becomes the joint
torque ``ratio * efficiency * u`` (``control.output_scale``). The inner controller runs
unchanged in its own units (its torque limit divided by the scale, see
``control.variants``); this wrapper only multiplies what it returns.
"""

from __future__ import annotations

import numpy as np

from exowalk.control.base import Controller
from exowalk.errors import ExowalkError
from exowalk.reference import Reference


class ScaledOutput:
    def __init__(self, inner: Controller, scale: float):
        if not (np.isfinite(scale) and scale > 0):
            raise ExowalkError("control.output_scale", f"must be positive and finite, got {scale}")
        self.inner = inner
        self.scale = float(scale)
        self.name = inner.name
        self._tau: np.ndarray | None = None

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        u = self.inner.step(t, q, dq, ref)
        if self._tau is None or self._tau.shape != np.shape(u):
            self._tau = np.zeros(np.shape(u))
        np.multiply(u, self.scale, out=self._tau)
        return self._tau

    def signals(self) -> dict[str, np.ndarray]:
        return self.inner.signals()
