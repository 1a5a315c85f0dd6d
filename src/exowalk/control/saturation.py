"""Saturation (eq. 31) and the saturating regressor s(x) of eq. 34 (Section IV-A).

``sat(d; lo, hi)`` clips a scalar to ``[lo, hi]`` (eq. 31: ``d < lo -> lo``, ``d > hi -> hi``).
``s(x) = x / (1 + |x|)`` is the paper's "selected saturated function": smooth, odd, with
``|s| < 1``; it is applied element-wise.

Both are numba ``@njit`` scalar functions, so they inline into the controller kernel, and
plain numpy versions (``sat_array``, ``s_array``) serve the tests and the analysis.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def sat(d: float, lo: float, hi: float) -> float:
    """Eq. 31 for one component: ``lo`` below, ``hi`` above, ``d`` in between."""
    if d < lo:
        return lo
    if d > hi:
        return hi
    return d


@njit(cache=True, inline="always")
def s(x: float) -> float:
    """The saturating function ``x / (1 + |x|)`` (Section IV-A), ``|s(x)| < 1``."""
    return x / (1.0 + abs(x))


def sat_array(d: np.ndarray, lo, hi) -> np.ndarray:
    """Eq. 31 element-wise (numpy)."""
    return np.minimum(np.maximum(d, lo), hi)


def s_array(x: np.ndarray) -> np.ndarray:
    """``x / (1 + |x|)`` element-wise (numpy)."""
    x = np.asarray(x, dtype=np.float64)
    return x / (1.0 + np.abs(x))
