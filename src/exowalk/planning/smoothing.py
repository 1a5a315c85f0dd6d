"""Sixth-degree smoothing polynomial of the DCM reference (eqs. 10-11).

Over a window of length ``T_t`` the reference is replaced, per coordinate, by

    zeta(s) = P_b P_t^{-1} P_zeta(s),   P_zeta(s) = [1, s, s^2, ..., s^6]^T,   s in [0, T_t],

where the abscissa ``s`` is the time since the window's start (the paper writes
``zeta_d^x`` for it; see docs/interpretation.md), ``P_b = [zeta_A, zeta_B, zeta_C, zetad_A,
zetad_C, zetadd_A, zetadd_C]`` holds the seven boundary conditions (position at 0, T_t/2 and
T_t; velocity at 0 and T_t; acceleration at 0 and T_t) and ``P_t`` (eq. 10) is the matrix
whose columns are ``P_zeta`` and its derivatives at those abscissae. The coefficient row
``c = P_b P_t^{-1}`` is obtained with ``np.linalg.solve(P_t.T, P_b.T)`` (never an explicit
inverse); one solve serves every window and both coordinates.
"""

from __future__ import annotations

import numpy as np

from exowalk.errors import ExowalkError

DEGREE = 6
N_COEF = DEGREE + 1


def pt_matrix(T_t: float) -> np.ndarray:
    """The paper's ``P_t`` (eq. 10), 7 x 7: row k is the power k, columns are the conditions
    (pos 0, pos T_t/2, pos T_t, vel 0, vel T_t, acc 0, acc T_t)."""
    if not T_t > 0:
        raise ExowalkError("gait.T_t", f"must be > 0, got {T_t}")
    T = float(T_t)
    k = np.arange(N_COEF, dtype=np.float64)
    M = np.zeros((N_COEF, N_COEF))
    M[:, 0] = k == 0
    M[:, 1] = (T / 2.0) ** k
    M[:, 2] = T**k
    M[1, 3] = 1.0
    M[1:, 4] = k[1:] * T ** (k[1:] - 1)
    M[2, 5] = 2.0
    M[2:, 6] = k[2:] * (k[2:] - 1) * T ** (k[2:] - 2)
    return M


def coefficients(T_t: float, Pb: np.ndarray) -> np.ndarray:
    """Polynomial coefficients ``c = P_b P_t^{-1}`` (eq. 11) for boundary rows ``Pb``.

    ``Pb`` has shape (..., 7) (any leading shape: windows, coordinates); the result has the
    same shape, ``c[..., k]`` multiplying ``s^k``.
    """
    Pb = np.asarray(Pb, dtype=np.float64)
    lead = Pb.shape[:-1]
    rhs = Pb.reshape(-1, N_COEF).T  # (7, m)
    c = np.linalg.solve(pt_matrix(T_t).T, rhs)  # P_t^T c^T = P_b^T
    return c.T.reshape(*lead, N_COEF)


def polyval(c: np.ndarray, s: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Evaluate ``sum_k c[..., k] d^deriv/ds^deriv s^k`` by Horner's rule (elementwise)."""
    c = np.asarray(c, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    n = c.shape[-1]
    k = np.arange(n, dtype=np.float64)
    fac = np.ones(n)
    for m in range(deriv):
        fac = fac * (k - m)
    d = (c * fac)[..., deriv:]
    out = np.zeros(np.broadcast_shapes(d.shape[:-1], s.shape)) + d[..., -1]
    for j in range(d.shape[-1] - 2, -1, -1):
        out = out * s + d[..., j]
    return out


def boundary_conditions(c: np.ndarray, T_t: float) -> np.ndarray:
    """The seven conditions a polynomial ``c`` meets, in ``P_b`` order (the inverse of
    :func:`coefficients`): ``c P_t``."""
    return np.asarray(c, dtype=np.float64) @ pt_matrix(T_t)
