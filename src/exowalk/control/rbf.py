"""Gaussian RBF network for H(x) = beta^T w(x) (eq. 26) and its update law (eq. 50).

Regressor (Section IV-A: 256 nodes, Gaussian basis, "variance 10", input [q_d, dq, ddq])::

    x   = [q_d (6), dq (6), ddq (6)]                       (18 inputs)
    w_j = exp(-||x - c_j||^2 / (2 var)),  j = 1..l          (l = 256, var = 10)

One regressor w(x) in R^l is shared by the joints; each joint i has its own weight vector
beta_i in R^l (the columns of ``beta``, shape (l, n)), so ``H_i = beta_i^T w(x)``: this is
the paper's notation beta = [beta_1 ... beta_n], w(x) = [w_1 ... w_l]^T.

Update law (eq. 50), with Phi_i = Phi I and sigma-modification rho, integrated by explicit
Euler at the controller period dt::

    d beta_i / dt = Phi_i alpha_i w(x) z_i - Phi_i rho beta_i

Centres: ``centres_on_cycle`` places the l centres on the planned periodic cycle, at l
equally spaced instants of one period: c_j = [q_d, dq_d, ddq_d](t_j). The network then
covers the states the gait visits (see docs/interpretation.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from exowalk.errors import ExowalkError

# Kernels keep the node index last (centres as (d, l), weights as (n, l)), so the inner loops
# over the l nodes are contiguous and vectorise.

@njit(cache=True, fastmath=True)
def rbf_features(x: np.ndarray, centres_t: np.ndarray, inv_2var: float, w: np.ndarray) -> None:
    """``w_j = exp(-||x - c_j||^2 / (2 var))``; ``centres_t`` holds the centres as columns (d, l)."""
    d, l = centres_t.shape
    for j in range(l):
        w[j] = 0.0
    for k in range(d):
        xk = x[k]
        for j in range(l):
            r = xk - centres_t[k, j]
            w[j] += r * r
    for j in range(l):
        w[j] = math.exp(-w[j] * inv_2var)


@njit(cache=True, fastmath=True)
def rbf_output(beta_t: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """``out_i = beta_i^T w``; ``beta_t`` holds beta_i as rows (n, l)."""
    n, l = beta_t.shape
    for i in range(n):
        acc = 0.0
        for j in range(l):
            acc += beta_t[i, j] * w[j]
        out[i] = acc


@njit(cache=True, fastmath=True)
def rbf_update(
    beta_t: np.ndarray, w: np.ndarray, z: np.ndarray, alpha: np.ndarray, phi: np.ndarray,
    rho: np.ndarray, dt: float, norms: np.ndarray,
) -> None:
    """One Euler step of eq. 50, ``beta_i += dt Phi_i (alpha_i w z_i - rho_i beta_i)``, and
    ``norms_i = ||beta_i||`` after it."""
    n, l = beta_t.shape
    for i in range(n):
        g = dt * phi[i] * alpha[i] * z[i]
        keep = 1.0 - dt * phi[i] * rho[i]
        acc = 0.0
        for j in range(l):
            b = keep * beta_t[i, j] + g * w[j]
            beta_t[i, j] = b
            acc += b * b
        norms[i] = math.sqrt(acc)


def centres_on_cycle(trajectory, n_nodes: int) -> np.ndarray:
    """``n_nodes`` centres [q_d, dq_d, ddq_d] at equally spaced instants of one planned period."""
    if n_nodes < 1:
        raise ExowalkError("control.arc.nodes", f"must be >= 1, got {n_nodes}")
    t0 = float(trajectory.periodic_start)
    T = float(trajectory.period)
    n = len(trajectory.joints)
    c = np.empty((n_nodes, 3 * n))
    for j in range(n_nodes):
        q, dq, ddq = trajectory.sample(t0 + T * j / n_nodes)
        c[j, :n], c[j, n:2 * n], c[j, 2 * n:] = q, dq, ddq
    return c


def features_numpy(x: np.ndarray, centres: np.ndarray, variance: float) -> np.ndarray:
    """Plain-numpy w(x), for checks."""
    d2 = ((np.asarray(x)[None, :] - centres) ** 2).sum(axis=1)
    return np.exp(-d2 / (2.0 * variance))
