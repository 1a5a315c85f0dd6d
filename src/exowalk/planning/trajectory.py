"""Compatibility: the shared reference types live in :mod:`exowalk.reference`."""

from exowalk.reference import (
    JointTrajectory,
    Reference,
    SpeedSchedule,
    gait_phase,
    gait_phase_array,
)

__all__ = ["JointTrajectory", "Reference", "SpeedSchedule", "gait_phase", "gait_phase_array"]
