"""Wearer segment parameters from de Leva (1996), male (shared/reference-data.md).

For a segment of length L of a wearer of mass m_b:
    mass m = f_m m_b,  COM at f_c L from the proximal joint,
    principal moments about the COM  I_a = m (r_a L)^2  for a in (sagittal, transverse, longitudinal).

Axes (docs/interpretation.md, Section III-A): de Leva's *sagittal* radius is about the
antero-posterior axis (x, the roll axis), the *transverse* one about the medio-lateral axis
(y, the pitch axis), the *longitudinal* one about the segment's long axis (z).
Segment lengths come from the config (``cfg.body``, the planner's geometry); the foot,
which the planner does not size, is de Leva's reference foot scaled with height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DELEVA_REF_HEIGHT = 1.741  # m, de Leva's reference male


@dataclass(frozen=True)
class SegmentTable:
    mass_fraction: float
    length_ref: float  # m, for the reference subject
    com_fraction: float  # from the proximal joint (the heel for the foot)
    radii: tuple[float, float, float]  # sagittal (x), transverse (y), longitudinal (z)


DELEVA_MALE: dict[str, SegmentTable] = {
    "thigh": SegmentTable(0.1416, 0.4222, 0.4095, (0.329, 0.329, 0.149)),
    "shank": SegmentTable(0.0433, 0.4340, 0.4459, (0.255, 0.249, 0.103)),
    "foot": SegmentTable(0.0137, 0.2581, 0.4415, (0.257, 0.245, 0.124)),
}


@dataclass(frozen=True)
class Segment:
    """One wearer segment: mass [kg], length [m], COM distance from proximal [m],
    principal inertia about the COM [kg m^2] in (x, y, z)."""

    mass: float
    length: float
    com_distance: float
    inertia: np.ndarray


def segment(name: str, body_mass: float, length: float) -> Segment:
    tab = DELEVA_MALE[name]
    m = tab.mass_fraction * body_mass
    r = np.array(tab.radii) * length
    return Segment(mass=m, length=length, com_distance=tab.com_fraction * length, inertia=m * r * r)


def foot_length(height: float) -> float:
    """de Leva's foot length scaled with height (0.264 m for 1.78 m)."""
    return DELEVA_MALE["foot"].length_ref * height / DELEVA_REF_HEIGHT
