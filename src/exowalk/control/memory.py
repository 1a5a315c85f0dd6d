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


# -- memory indexed by gait phase (beyond the paper) ------------------------------------------
#
# ``PhaseMemory`` holds ``B`` bins over one gait cycle, bin b at phase b / B. The controller
# reads phi_hat at the phase p in [0, 1) of the reference (position x = p B, snapped to the
# nearest bin within 1e-6 bins) by linear interpolation between bins floor(x) and floor(x) + 1
# (mod B), and writes the new phi_hat into the nearest bin round(x) (mod B). So each bin holds
# the value written the last time its phase was visited, whatever the walking speed.
#
# "Last time" means in an earlier cycle: a bin already written in the current cycle is read
# at the value it had before (its previous visit), never at this cycle's. Without this, when a
# cycle has more ticks than bins (slower walking) a tick would read the bin written one tick
# before, and the repetitive law would become a fast integrator of z inside the cycle instead
# of a correction one period later. Each bin therefore keeps two rows, its last value ``cur``
# and the value before, ``old``, with the cycle ``stamp`` of its last write; cycles are counted
# by the kernel at each wrap of the phase (x falling by B / 2 or more). Before its first
# visit a bin holds 0 (phi_hat = 0 on [-T, 0]).
#
# With a constant period and B = T / dt every tick lands on one bin, each bin is visited once a
# cycle, and read / write are exactly the time memory's ``m(k - P)`` / ``m(k)``.

_BIN_SNAP = 1e-6  # a position within this many bins of a whole bin is that bin
PM_LAST, PM_CYCLE = 0, 1  # entries of PhaseMemory.state


@njit(cache=True)
def phase_position(phase: float, bins: int, state: np.ndarray) -> float:
    """Bin position of ``phase`` (snapped), advancing the cycle count at a wrap."""
    x = phase * bins
    r = math.floor(x + 0.5)
    if abs(x - r) < _BIN_SNAP:
        x = r
    if x >= bins:
        x -= bins
    if x <= state[PM_LAST] - 0.5 * bins:
        state[PM_CYCLE] += 1.0
    state[PM_LAST] = x
    return x


@njit(cache=True)
def _bin_value(buf: np.ndarray, stamp: np.ndarray, b: int, cycle: float, i: int) -> float:
    return buf[1, b, i] if stamp[b] == cycle else buf[0, b, i]


@njit(cache=True)
def phase_read(buf: np.ndarray, stamp: np.ndarray, x: float, cycle: float, out: np.ndarray) -> None:
    """``out`` = the memory at bin position ``x``, linear between neighbouring bins."""
    bins = buf.shape[1]
    b0 = int(math.floor(x))
    w = x - b0
    b0 = b0 % bins
    n = out.shape[0]
    if w == 0.0:
        for i in range(n):
            out[i] = _bin_value(buf, stamp, b0, cycle, i)
        return
    b1 = (b0 + 1) % bins
    for i in range(n):
        out[i] = (1.0 - w) * _bin_value(buf, stamp, b0, cycle, i) + w * _bin_value(buf, stamp, b1, cycle, i)


@njit(cache=True)
def phase_write(buf: np.ndarray, stamp: np.ndarray, x: float, cycle: float, value: np.ndarray) -> None:
    """Store ``value`` in the bin nearest to ``x``; its previous value is kept as ``old``."""
    bins = buf.shape[1]
    b = int(math.floor(x + 0.5)) % bins
    n = value.shape[0]
    if stamp[b] != cycle:  # first write of this cycle: the last value becomes the old one
        for i in range(n):
            buf[1, b, i] = buf[0, b, i]
        stamp[b] = cycle
    for i in range(n):
        buf[0, b, i] = value[i]


class PhaseMemory:
    """``bins`` values per gait cycle for ``n`` signals: ``buf[0]`` last, ``buf[1]`` previous."""

    def __init__(self, bins: int, n: int):
        bins = int(bins)
        if bins < 2:
            raise ExowalkError("control.arc.phase_bins", f"must be >= 2, got {bins}")
        self.bins = bins
        self.buf = np.zeros((2, bins, int(n)))
        self.stamp = np.full(bins, -1.0)
        self.state = np.zeros(2)  # [last bin position, cycle count]

    def reset(self) -> None:
        self.buf[:] = 0.0
        self.stamp[:] = -1.0
        self.state[:] = 0.0

    @property
    def values(self) -> np.ndarray:
        """(bins, n): each bin's last written value (a view)."""
        return self.buf[0]
