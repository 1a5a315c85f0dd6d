"""The PD baseline of Section IV-B: ``tau = -K_cp e - K_cd de`` with ``e = q - q_d``.

Gains (paper): K_cp = diag[250, 80, 250, 60, 250, 250] N m/rad,
K_cd = diag[0.5, 0.6, 0.5, 0.2, 1, 1] N m s/rad, in joint order lhp, lkp, rhp, rkp, rhr, lhr.

A non-finite or absurd measurement (NaN, inf or |value| >= 1e6 in q or dq, as for ARC) is never
turned into a torque: the step returns zero torque and raises the ``input_fault`` signal for
that tick. The law runs in one small numba kernel on preallocated arrays (no allocation per
tick); ``tests/test_pd.py`` checks it against the closed form.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from exowalk.config.control import PDConfig
from exowalk.control.base import StepInputs
from exowalk.errors import ExowalkError
from exowalk.reference import Reference

ABSURD = 1e6  # rad or rad/s: no encoder reads this


@njit(cache=True)
def pd_kernel(q, dq, qd, dqd, kp, kd, out) -> bool:
    """out = -kp (q - qd) - kd (dq - dqd); zero and False for an absurd or non-finite input."""
    n = q.shape[0]
    ok = True
    for i in range(n):
        # NaN compares False, so this refuses non-finite and absurd values alike.
        if not (abs(q[i]) < ABSURD and abs(dq[i]) < ABSURD):
            ok = False
    if ok:
        for i in range(n):
            out[i] = -kp[i] * (q[i] - qd[i]) - kd[i] * (dq[i] - dqd[i])
            if not np.isfinite(out[i]):
                ok = False
    if not ok:
        for i in range(n):
            out[i] = 0.0
    return ok


class PDController:
    name = "pd"

    def __init__(self, cfg: PDConfig | None = None):
        cfg = cfg or PDConfig()
        self.K_cp = np.array(cfg.K_cp, dtype=np.float64)
        self.K_cd = np.array(cfg.K_cd, dtype=np.float64)
        self._tau = np.zeros(self.K_cp.size)
        self._fault = np.zeros(1)
        self._inputs = StepInputs(self.K_cp.size)

    def reset(self) -> None:
        self._tau[:] = 0.0
        self._fault[0] = 0.0

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        x = self._inputs
        x.load(q, dq, ref)  # own buffers: one array type for the kernel (control.base.StepInputs)
        ok = pd_kernel(x.q, x.dq, x.qd, x.dqd, self.K_cp, self.K_cd, self._tau)
        self._fault[0] = 0.0 if ok else 1.0
        return self._tau

    def signals(self) -> dict[str, np.ndarray]:
        return {"input_fault": self._fault}


@njit(cache=True)
def _ff_index(t: float, phase: float, dt: float, k0: int, ticks: int, n_rows: int) -> int:
    """Row of the feedforward table: by gait phase in the periodic part, by time before it."""
    if phase >= 0.0 and phase < 1.0:
        k = k0 + int(math.floor(phase * ticks + 0.5))
    else:
        k = int(math.floor(t / dt + 0.5)) if t >= 0.0 else 0
    if k >= n_rows:
        k = n_rows - 1
    return k


class PDFFController(PDController):
    """PD + inverse-dynamics feedforward of the nominal model along the reference (``pd-ff``).

    ``tau = -K_cp e - K_cd de + tau_ID(q_d, dq_d, ddq_d)``, with tau_ID (Pinocchio RNEA of the
    controller's model, ``control.nominal``, plus the drive's viscous friction) tabulated before
    the run over the initial step and one cycle (``tau_ff`` rows at ``dt``): the controller
    imports no model. The periodic part is read by the reference's gait phase, the initial part
    by time. A bad measurement gives zero torque and ``input_fault``, as for PD."""

    name = "pd-ff"

    def __init__(self, cfg: PDConfig, *, tau_ff: np.ndarray, dt: float, periodic_start: float, period: float):
        super().__init__(cfg)
        self.tau_ff = np.ascontiguousarray(tau_ff, dtype=np.float64)
        if self.tau_ff.ndim != 2 or self.tau_ff.shape[1] != self.K_cp.size or not np.isfinite(self.tau_ff).all():
            raise ExowalkError("pd-ff", "the feedforward table must be finite, one column per joint")
        self.dt = float(dt)
        self.k0 = int(round(periodic_start / dt))
        self.ticks = int(round(period / dt))
        self._ff = np.zeros(self.K_cp.size)

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        super().step(t, q, dq, ref)
        if self._fault[0] == 0.0:
            k = _ff_index(float(t), float(ref.phase), self.dt, self.k0, self.ticks, self.tau_ff.shape[0])
            self._ff[:] = self.tau_ff[k]
            self._tau += self._ff
        return self._tau

    def signals(self) -> dict[str, np.ndarray]:
        return {"input_fault": self._fault, "ff": self._ff}
