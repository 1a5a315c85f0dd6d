"""Linear inverted pendulum and its divergent component of motion (eqs. 1-9).

Per horizontal coordinate, with COM position ``x``, ZMP ``p`` and ``omega = sqrt(g / h)``:

- (1) ``d/dt [x, xd] = A [x, xd] + B p``,  ``A = [[0, 1], [omega^2, 0]]``, ``B = [0, -omega^2]``;
- (2)-(4) eigen-decomposition ``V = [v-, v+]``, ``v-+ = [1, -+omega]``: the convergent part
  ``eta`` decays as ``exp(-omega t)``, the divergent part ``zeta`` grows as ``exp(omega t)``;
- (5) DCM ``zeta = x + xd / omega``;
- (6) COM  ``xd = -omega (x - zeta)``  (stable: the COM follows the DCM);
- (7) DCM  ``zetad = omega (zeta - p)`` (unstable: the ZMP pushes the DCM);
- (8) constant ZMP: ``zeta(t) = exp(omega t) zeta0 + (1 - exp(omega t)) p``;
- (9) ZMP that brings ``zeta`` to ``zeta_d`` in ``dT`` with a constant ZMP:
  ``p = (zeta_d - b zeta) / (1 - b)``, ``b = exp(omega dT)``.

All functions work elementwise on arrays (any shape, SI units).
"""

from __future__ import annotations

import numpy as np

from exowalk.errors import ExowalkError


def omega(g: float, h: float) -> float:
    """Natural frequency of the LIPM, ``sqrt(g / h)`` [1/s] (eq. 1)."""
    if not (g > 0 and h > 0):
        raise ExowalkError("gait.h", f"g and h must be > 0, got g={g}, h={h}")
    return float(np.sqrt(g / h))


def state_matrices(w: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` and ``B`` of eq. 1."""
    return np.array([[0.0, 1.0], [w * w, 0.0]]), np.array([0.0, -w * w])


def eigenbasis(w: float) -> np.ndarray:
    """``V = [v-, v+]`` of eq. 2 (columns ``[1, -omega]`` and ``[1, omega]``)."""
    return np.array([[1.0, 1.0], [-w, w]])


def dcm(x, xd, w: float):
    """DCM from the COM state, eq. 5."""
    return x + xd / w


def com_velocity(x, zeta, w: float):
    """COM velocity from COM and DCM, eq. 6."""
    return -w * (x - zeta)


def dcm_velocity(zeta, p, w: float):
    """DCM velocity from DCM and ZMP, eq. 7."""
    return w * (zeta - p)


def dcm_constant_zmp(zeta0, p, t, w: float):
    """DCM after time ``t`` under the constant ZMP ``p``, eq. 8."""
    e = np.exp(w * np.asarray(t, dtype=np.float64))
    return e * zeta0 + (1.0 - e) * p


def preview_gain(w: float, dT: float) -> float:
    """``b = exp(omega dT)`` of eq. 9."""
    return float(np.exp(w * dT))


def zmp_control(zeta_d, zeta, b: float):
    """The DCM control law, eq. 9: ``p = zeta_d / (1 - b) - b zeta / (1 - b)``."""
    return (zeta_d - b * zeta) / (1.0 - b)
