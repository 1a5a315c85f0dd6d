"""A session's walk, made before the loop: the step-length variants and the drives' speed limit.

:func:`make_walk` plans, before the first deadline, every step length a session may command
(:func:`~exowalk.planning.variants.plan_step_variants`, ``hardware.adjust``) and bounds the
reference's joint speed per joint by the smaller of the drive's speed limit
(:func:`exowalk.model.drive.drive_params`: 5000 r/min through 160:1, 3.27 rad/s) and 90 % of
``hardware.safety.velocity_limit`` (the supervisor's rule for a reference,
:func:`~exowalk.hardware.supervisor.check_reference`).
"""

from __future__ import annotations

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.hardware.session import step_boundaries
from exowalk.hardware.supervisor import REFERENCE_HEADROOM
from exowalk.hardware.walk import WalkSchedule
from exowalk.reference import JointTrajectory


def speed_limit(cfg: ExowalkConfig) -> np.ndarray:
    """Per joint, the fastest reference the drives and the supervisor allow [rad/s]."""
    from exowalk.model.drive import drive_params

    v = REFERENCE_HEADROOM * np.asarray(cfg.hardware.safety.velocity_limit, dtype=np.float64)
    return np.minimum(v, float(drive_params(cfg.plant.drive).speed_limit))


def make_walk(cfg: ExowalkConfig, trajectory: JointTrajectory, stops, plan=None, variants: bool = True) -> WalkSchedule:
    """The session's :class:`~exowalk.hardware.walk.WalkSchedule`: with ``variants`` (and a plan
    to take its stretch from) the step lengths are planned now; else only the speed changes."""
    from exowalk.planning.variants import plan_step_variants

    a = cfg.hardware.adjust
    vs = None
    if variants and plan is not None:
        stretch = float(plan.meta.get("stretch", cfg.gait.stretch))
        vs = plan_step_variants(cfg, trajectory, stretch, a.step_step, a.step_min, a.step_max)
    return WalkSchedule(trajectory, vs, step_boundaries(stops, trajectory), speed_limit(cfg),
                        a.speed_step, a.speed_min, a.speed_max)
