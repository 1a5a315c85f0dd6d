"""Small compiled kernels of the 1 kHz loop (numba): one call instead of several numpy calls.

Each is the obvious loop over the joints; the plant and the loop use them so a tick
allocates nothing and crosses into compiled code a few times only.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def saturate(tau, limit, out, saturated):
    """out = clip(tau, -limit, limit); saturated[i] += 1 where clipped. False if tau has NaN/inf."""
    finite = True
    for i in range(tau.shape[0]):
        x = tau[i]
        if not np.isfinite(x):
            finite = False
            out[i] = 0.0
            continue
        lim = limit[i]
        if x > lim:
            out[i] = lim
            saturated[i] += 1
        elif x < -lim:
            out[i] = -lim
            saturated[i] += 1
        else:
            out[i] = x
    return finite


@njit(cache=True)
def push(tau, dist, k, qfrc, dof):
    """qfrc[dof[i]] = tau[i] - dist[k, i]: the generalised force held over one period."""
    for i in range(tau.shape[0]):
        qfrc[dof[i]] = tau[i] - dist[k, i]


@njit(cache=True)
def gather(qpos, qvel, qadr, dadr, q, dq):
    """q[i] = qpos[qadr[i]], dq[i] = qvel[dadr[i]]: the joint state in exowalk's order."""
    for i in range(q.shape[0]):
        q[i] = qpos[qadr[i]]
        dq[i] = qvel[dadr[i]]


@njit(cache=True)
def load_row(k, QD, DQD, DDQD, q, dq, ddq):
    """Reference row k into the Reference's arrays."""
    for i in range(q.shape[0]):
        q[i] = QD[k, i]
        dq[i] = DQD[k, i]
        ddq[i] = DDQD[k, i]


@njit(cache=True)
def store_state(k, q, dq, Q, DQ):
    for i in range(q.shape[0]):
        Q[k, i] = q[i]
        DQ[k, i] = dq[i]


@njit(cache=True)
def store_torque(k, tau_cmd, tau, TAUC, TAU):
    for i in range(tau.shape[0]):
        TAUC[k, i] = tau_cmd[i]
        TAU[k, i] = tau[i]
