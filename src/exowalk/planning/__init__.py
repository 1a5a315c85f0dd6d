"""Gait planning (Section II): LIPM/DCM, footsteps, DCM reference and smoothing, COM,
swing ankles, inverse kinematics, and the pipeline that yields a periodic JointTrajectory."""

from exowalk.planning.gait import GaitPlan, plan_gait  # noqa: E402
from exowalk.planning.io import write_plan  # noqa: E402
from exowalk.reference import JointTrajectory, Reference

__all__ = ["GaitPlan", "JointTrajectory", "Reference", "plan_gait", "write_plan"]
