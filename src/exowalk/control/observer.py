"""Disturbance observer (eqs. 51-55), the nominal inertia M_d(q) and h(x) of eq. 25.

Nominal model (Section IV-A), joints q1..q6 = lhp, lkp, rhp, rkp, rhr, lhr::

    M_d(q) = 0.001 diag[1 + 0.1 sin q2, 1 + 0.1 cos q1, 1 + 0.1 sin q4,
                        0.2 (1 + 0.1 cos q3), 1 + 0.1 sin q6, 1 + 0.1 cos q5]

h(x) (eq. 25): ``h = int_0^1 M_d v dtheta + z^T int_0^1 theta (dM_d/dx1 . x1_dot) z dtheta``.
M_d depends on q only, not on ``theta z + v_f``, so the first integral is ``M_d v`` and the
quadratic form, written per joint as the vector that ``z^T alpha [.]`` multiplies in (25),
is ``1/2 (dM_d/dt) z``::

    h_i = M_d,ii v_i + 1/2 Mdot_d,ii z_i,     v = -ddq_d + Lambda de   (eq. 21, see docs)

Observer: the auxiliary variable R = Q2 - K_d x2 (51) is estimated by (54) and gives (55)::

    dR_hat/dt = -K_d M_d^-1 (beta_hat^T w - h + tau + phi_hat^T s + Q2_hat)     (54)
    Q2_hat    = R_hat + K_d x2                                                  (55)

``beta_hat^T w - h`` is the estimate of P(x) (since H = P + h = beta^T w, eq. 26) and
``phi_hat^T s`` that of Q1 (eq. 27). With the plant ``M_d x2_dot = P + tau + Q1 + Q2`` (17)
the error Q2_tilde = Q2 - Q2_hat obeys
``dQ2_tilde/dt = dQ2/dt - K_d M_d^-1 (P_tilde + Q1_tilde + Q2_tilde)``: when P and Q1 are
known exactly and Q2 is constant, Q2_hat converges to Q2 at the rate K_d / M_d (2.5 1/s with
the paper's values) — and in discrete time, with the plant stepped by the same explicit Euler
rule, each tick multiplies the error by exactly ``1 - dt K_d / M_d(q)``.

The kernels work on one joint vector at a time and allocate nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MD_SCALE = 0.001  # the paper's 0.001 factor


@njit(cache=True)
def md_diag(q: np.ndarray, out: np.ndarray) -> None:
    """Diagonal of the paper's nominal inertia M_d(q) (Section IV-A)."""
    out[0] = MD_SCALE * (1.0 + 0.1 * math.sin(q[1]))
    out[1] = MD_SCALE * (1.0 + 0.1 * math.cos(q[0]))
    out[2] = MD_SCALE * (1.0 + 0.1 * math.sin(q[3]))
    out[3] = MD_SCALE * 0.2 * (1.0 + 0.1 * math.cos(q[2]))
    out[4] = MD_SCALE * (1.0 + 0.1 * math.sin(q[5]))
    out[5] = MD_SCALE * (1.0 + 0.1 * math.cos(q[4]))


@njit(cache=True)
def md_dot(q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """Time derivative of diag M_d(q) along the motion: sum_k dM_d,ii/dq_k dq_k."""
    out[0] = MD_SCALE * 0.1 * math.cos(q[1]) * dq[1]
    out[1] = -MD_SCALE * 0.1 * math.sin(q[0]) * dq[0]
    out[2] = MD_SCALE * 0.1 * math.cos(q[3]) * dq[3]
    out[3] = -MD_SCALE * 0.02 * math.sin(q[2]) * dq[2]
    out[4] = MD_SCALE * 0.1 * math.cos(q[5]) * dq[5]
    out[5] = -MD_SCALE * 0.1 * math.sin(q[4]) * dq[4]


@njit(cache=True)
def h_term(md: np.ndarray, mddot: np.ndarray, v: np.ndarray, z: np.ndarray, out: np.ndarray) -> None:
    """h(x) of eq. 25 for a q-only diagonal M_d: ``M_d v + 1/2 Mdot_d z``."""
    for i in range(out.shape[0]):
        out[i] = md[i] * v[i] + 0.5 * mddot[i] * z[i]


@njit(cache=True)
def observer_output(r_hat: np.ndarray, kd: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """Eq. 55: ``Q2_hat = R_hat + K_d x2``."""
    for i in range(out.shape[0]):
        out[i] = r_hat[i] + kd[i] * dq[i]


@njit(cache=True)
def observer_advance(
    r_hat: np.ndarray,
    kd: np.ndarray,
    md: np.ndarray,
    p_hat: np.ndarray,
    tau: np.ndarray,
    q1_hat: np.ndarray,
    q2_hat: np.ndarray,
    dt: float,
) -> None:
    """One explicit Euler step of eq. 54; ``p_hat = beta_hat^T w - h``, ``q1_hat = phi_hat^T s``."""
    for i in range(r_hat.shape[0]):
        r_hat[i] -= dt * kd[i] / md[i] * (p_hat[i] + tau[i] + q1_hat[i] + q2_hat[i])


def observer_start(kd: np.ndarray, dq: np.ndarray, r_hat: np.ndarray) -> None:
    """Initial R_hat = -K_d x2(0), so that Q2_hat(0) = 0."""
    np.multiply(-np.asarray(kd), dq, out=r_hat)
