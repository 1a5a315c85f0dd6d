"""The PD baseline of Section IV-B: ``tau = -K_cp e - K_cd de`` with ``e = q - q_d``.

Gains (paper): K_cp = diag[250, 80, 250, 60, 250, 250] N m/rad,
K_cd = diag[0.5, 0.6, 0.5, 0.2, 1, 1] N m s/rad, in joint order lhp, lkp, rhp, rkp, rhr, lhr.

A non-finite or absurd measurement (NaN, inf or |value| >= 1e6 in q or dq, as for ARC) is never
turned into a torque: the step returns zero torque and raises the ``input_fault`` signal for
that tick. The law runs in one small numba kernel on preallocated arrays (no allocation per
tick); ``tests/test_pd.py`` checks it against the closed form.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from exowalk.config.control import PDConfig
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

    def reset(self) -> None:
        self._tau[:] = 0.0
        self._fault[0] = 0.0

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        ok = pd_kernel(q, dq, ref.q, ref.dq, self.K_cp, self.K_cd, self._tau)
        self._fault[0] = 0.0 if ok else 1.0
        return self._tau

    def signals(self) -> dict[str, np.ndarray]:
        return {"input_fault": self._fault}
