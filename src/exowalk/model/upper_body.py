"""The wearer's head-arms-trunk (HAT) as one rigid mass on the pelvis, from de Leva (1996), male.

The bench-test description (``description.py``) carries only the legs; a walking model
needs the rest of the wearer. de Leva's male segment table (Table 4, the same source as the
leg segments in ``anthropometry.py``) for the reference subject (1.741 m):

======================  ==========  ==============  ======================
segment (endpoints)     mass frac.  length [m]      COM from the 1st point
======================  ==========  ==============  ======================
head (VERT - CERV)      0.0694      0.2429          0.5002
trunk (CERV - MIDH)     0.4346      0.6033          0.4486
upper arm (SJC - EJC)   0.0271      0.2817          0.5772
forearm (EJC - WJC)     0.0162      0.2689          0.4574
hand (WJC - DAC3)       0.0061      0.0862          0.7900
======================  ==========  ==============  ======================

HAT mass fraction = head + trunk + 2 (upper arm + forearm + hand) = 0.6028, which is exactly
1 - 2 (thigh + shank + foot) = 1 - 2 (0.1416 + 0.0433 + 0.0137): with the legs of the
description the wearer weighs ``body.mass``. (Winter's Dempster-based HAT, 0.678, belongs
with Winter's lighter thighs, 0.100; mixing it with de Leva's legs would add 7.5 % to the
wearer.) de Leva's trunk includes the pelvis (its lower part ends at the hip-joint centres,
MIDH), so the wearer's pelvis is in the HAT.

Upright standing, arms hanging, every segment COM on the vertical through MIDH, the
shoulder-joint centres (SJC) at the suprasternale, i.e. ``0.5319 m`` (de Leva's SUPR - MIDH
trunk length) above MIDH. The HAT COM height above the hip axis is the mass-weighted mean,
scaled with stature:

    z_HAT = (sum_i f_i z_i / sum_i f_i) * height / 1.741  =  0.3617 m * height / 1.741
          (0.370 m for 1.78 m; Winter's HAT, 0.626 of trochanter-to-shoulder: 0.32 m).

``body.hat_com_height`` overrides it. Inertia about the HAT COM: de Leva's trunk radii of
gyration (sagittal 0.328, transverse 0.306, longitudinal 0.169 of the CERV-MIDH length)
applied to the HAT mass; it does not enter the planned gait's ZMP (the pelvis stays upright,
so the HAT never rotates), only the random-motion cross-checks.
"""

from __future__ import annotations

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.model.anthropometry import DELEVA_REF_HEIGHT
from exowalk.model.description import Inertial

# (mass fraction, length [m], COM fraction from the first (upper) endpoint)
DELEVA_HAT: dict[str, tuple[float, float, float]] = {
    "head": (0.0694, 0.2429, 0.5002),
    "trunk": (0.4346, 0.6033, 0.4486),
    "upper_arm": (0.0271, 0.2817, 0.5772),
    "forearm": (0.0162, 0.2689, 0.4574),
    "hand": (0.0061, 0.0862, 0.7900),
}
SUPR_ABOVE_MIDH = 0.5319  # m, de Leva's trunk SUPR - MIDH length (reference subject)
TRUNK_RADII = (0.328, 0.306, 0.169)  # de Leva trunk, sagittal (x) / transverse (y) / longitudinal (z)


def hat_fraction() -> float:
    """Mass fraction of head + trunk + both arms (0.6028)."""
    f = DELEVA_HAT
    return f["head"][0] + f["trunk"][0] + 2 * (f["upper_arm"][0] + f["forearm"][0] + f["hand"][0])


def hat_com_height_ref() -> float:
    """HAT COM above the hip-joint centres of de Leva's reference subject [m] (0.3617)."""
    f = DELEVA_HAT
    trunk_len = f["trunk"][1]
    parts: list[tuple[float, float]] = []  # (mass fraction, height above MIDH)
    parts.append((f["trunk"][0], trunk_len * (1.0 - f["trunk"][2])))
    parts.append((f["head"][0], trunk_len + f["head"][1] * (1.0 - f["head"][2])))
    top = SUPR_ABOVE_MIDH  # shoulder joint centre
    for seg in ("upper_arm", "forearm", "hand"):
        m, length, c = f[seg]
        parts.append((2 * m, top - c * length))
        top -= length
    m = sum(p[0] for p in parts)
    return sum(p[0] * p[1] for p in parts) / m


def hat_inertial(cfg: ExowalkConfig) -> Inertial:
    """The HAT as one rigid mass in the pelvis frame (origin at the middle of the hip axis)."""
    b = cfg.body
    mass = hat_fraction() * b.mass
    z = getattr(b, "hat_com_height", None)
    if z is None:
        z = hat_com_height_ref() * b.height / DELEVA_REF_HEIGHT
    length = DELEVA_HAT["trunk"][1] * b.height / DELEVA_REF_HEIGHT
    r = np.array(TRUNK_RADII) * length
    return Inertial(mass, (0.0, 0.0, float(z)), np.diag(mass * r * r))
