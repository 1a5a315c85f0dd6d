"""The PD baseline of Section IV-B: ``tau = -K_cp e - K_cd de`` with ``e = q - q_d``.

Gains (paper): K_cp = diag[250, 80, 250, 60, 250, 250] N m/rad,
K_cd = diag[0.5, 0.6, 0.5, 0.2, 1, 1] N m s/rad, in joint order lhp, lkp, rhp, rkp, rhr, lhr.

A non-finite or absurd measurement (NaN, inf or |value| >= 1e6 in q or dq, as for ARC) is never
turned into a torque: the step returns zero torque and raises the ``input_fault`` signal for
that tick.
"""

from __future__ import annotations

import numpy as np

from exowalk.config.control import PDConfig
from exowalk.planning.trajectory import Reference


ABSURD = 1e6  # rad or rad/s: no encoder reads this


class PDController:
    name = "pd"

    def __init__(self, cfg: PDConfig | None = None):
        cfg = cfg or PDConfig()
        self.K_cp = np.array(cfg.K_cp, dtype=np.float64)
        self.K_cd = np.array(cfg.K_cd, dtype=np.float64)
        n = self.K_cp.size
        self._tau = np.zeros(n)
        self._e = np.zeros(n)
        self._de = np.zeros(n)
        self._fault = np.zeros(1)

    def reset(self) -> None:
        self._tau[:] = 0.0
        self._fault[0] = 0.0

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        # NaN compares False, so this refuses non-finite and absurd (|x| >= 1e6) measurements alike.
        if not ((np.abs(q) < ABSURD).all() and (np.abs(dq) < ABSURD).all()):
            self._tau[:] = 0.0
            self._fault[0] = 1.0
            return self._tau
        np.subtract(q, ref.q, out=self._e)
        np.subtract(dq, ref.dq, out=self._de)
        np.multiply(self.K_cp, self._e, out=self._tau)
        self._tau += self.K_cd * self._de
        np.negative(self._tau, out=self._tau)
        if not np.isfinite(self._tau).all():
            self._tau[:] = 0.0
            self._fault[0] = 1.0
        else:
            self._fault[0] = 0.0
        return self._tau

    def signals(self) -> dict[str, np.ndarray]:
        return {"input_fault": self._fault}
