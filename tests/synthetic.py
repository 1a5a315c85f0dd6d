"""A smooth periodic stand-in gait for the tests that need a reference but not the planner."""

from __future__ import annotations

import math

import numpy as np

from exowalk.reference import JointTrajectory


def synthetic_trajectory(period: float = 5.2, dt: float = 0.001, cycles: int = 2) -> JointTrajectory:
    """Hip +-15 deg, knee 5..45 deg, roll +-3 deg: sines of the gait frequency 1/period."""
    t = np.arange(int(round(cycles * period / dt)) + 1) * dt
    w = 2.0 * math.pi / period
    d = math.pi / 180.0
    amp = np.array([15, 20, 15, 20, 3, 3]) * d
    off = np.array([5, 25, 5, 25, 0, 0]) * d
    ph = np.array([0.0, -0.5 * math.pi, math.pi, 0.5 * math.pi, math.pi, 0.0])
    arg = w * t[:, None] + ph
    q = off + amp * np.sin(arg)
    dq = amp * w * np.cos(arg)
    ddq = -amp * w * w * np.sin(arg)
    return JointTrajectory(dt=dt, q=q, dq=dq, ddq=ddq, period=period, periodic_start=0.0)
