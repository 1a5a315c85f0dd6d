"""Gait planning (Section II): LIPM/DCM, footsteps, DCM reference and smoothing, COM,
swing ankles, inverse kinematics, and the pipeline that yields a periodic JointTrajectory."""

from exowalk.planning.trajectory import JointTrajectory, Reference

__all__ = ["JointTrajectory", "Reference"]
