"""Periodic memory of one period T: what the repetitive laws (35), (49) call ``phi_hat(t - T)``.

The memory is a ring buffer indexed by the controller tick ``k`` (``t = t0 + k dt``), one row
of ``n`` values per tick. With ``P = T / dt`` ticks per period:

* ``P`` whole: ``read(k)`` returns exactly (bit for bit) the row written at tick ``k - P``;
* ``P`` not whole (``P = N + f``, ``0 < f < 1``): the value at ``t - T`` lies between the
  rows written at ``k - N`` and ``k - N - 1``, and ``read`` interpolates linearly,
  ``(1 - f) m[k - N] + f m[k - N - 1]``, so the period is kept exactly on average instead of
  drifting by ``f`` ticks per period;
* before one period has passed (``k - P < 0``) the memory returns 0: the laws' initial
  condition ``phi_hat = 0`` on ``[-T, 0]``.

A tick that was never written (the loop skipped it) holds the row of one buffer length
earlier, i.e. of about one period before: a stale but bounded value.

``PeriodicMemory`` owns the buffer; ``mem_read`` / ``mem_write`` are the numba kernels the
controller calls on it without allocating.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from exowalk.errors import ExowalkError

_WHOLE_TOL = 1e-9  # a period within this many ticks of a whole number counts as whole


def split_period(period_ticks: float) -> tuple[int, float]:
    """``T / dt`` as ``(N, f)`` with ``N`` whole and ``0 <= f < 1`` (snapped to 0 near whole)."""
    p = float(period_ticks)
    if not (math.isfinite(p) and p >= 2.0):
        raise ExowalkError("period", f"must be at least two controller ticks, got {p!r} ticks")
    n = int(math.floor(p))
    f = p - n
    if f < _WHOLE_TOL:
        f = 0.0
    elif f > 1.0 - _WHOLE_TOL:
        n, f = n + 1, 0.0
    return n, f


@njit(cache=True)
def mem_read(buf: np.ndarray, k: int, n_int: int, frac: float, out: np.ndarray) -> None:
    """``out = m(k - P)`` with ``P = n_int + frac`` ticks; zero before the first period."""
    length = buf.shape[0]
    k0 = k - n_int
    n = out.shape[0]
    if k0 < 0:
        for i in range(n):
            out[i] = 0.0
        return
    r0 = k0 % length
    if frac == 0.0:
        for i in range(n):
            out[i] = buf[r0, i]
        return
    k1 = k0 - 1
    if k1 < 0:
        for i in range(n):
            out[i] = (1.0 - frac) * buf[r0, i]
        return
    r1 = k1 % length
    for i in range(n):
        out[i] = (1.0 - frac) * buf[r0, i] + frac * buf[r1, i]


@njit(cache=True)
def mem_write(buf: np.ndarray, k: int, value: np.ndarray) -> None:
    """Store ``value`` as the row of tick ``k``."""
    r = k % buf.shape[0]
    for i in range(value.shape[0]):
        buf[r, i] = value[i]


class PeriodicMemory:
    """A memory of one period of ``period_ticks`` controller ticks for ``n`` values per tick."""

    def __init__(self, period_ticks: float, n: int):
        self.n_int, self.frac = split_period(period_ticks)
        # N + 2 rows: reading k - N - 1 while writing k never touches the row being written.
        self.buf = np.zeros((self.n_int + 2, int(n)))

    @property
    def period_ticks(self) -> float:
        return self.n_int + self.frac

    def reset(self) -> None:
        self.buf[:] = 0.0

    def read(self, k: int, out: np.ndarray | None = None) -> np.ndarray:
        out = np.zeros(self.buf.shape[1]) if out is None else out
        mem_read(self.buf, int(k), self.n_int, self.frac, out)
        return out

    def write(self, k: int, value: np.ndarray) -> None:
        mem_write(self.buf, int(k), np.ascontiguousarray(value, dtype=np.float64))
