"""Backends by name (``exowalk run --backend NAME``) and the reference the loop follows.

``mock``      :class:`~exowalk.hardware.bus.MockBus`, six independent joints, no I/O;
``sim``       the MuJoCo plant stepped one period per cycle (real time, since the loop is);
``canopen``   CiA-402 drives over CANopen (python-can + canopen); on the ``virtual``
              interface simulated drives answer (``hardware.canopen.simulate_drives``);
``ethercat``  CiA-402 drives over EtherCAT (CoE) with pysoem (optional extra).
"""

from __future__ import annotations

import math

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.errors import ExowalkError
from exowalk.joints import N_JOINTS
from exowalk.planning.trajectory import JointTrajectory

BACKENDS = ("sim", "mock", "canopen", "ethercat")


def open_backend(name: str, cfg: ExowalkConfig, q0: np.ndarray | None = None):
    """A connected, configured (not yet enabled) JointBus; with ``hardware.sim_faults``, wrapped
    in the fault drills' :class:`~exowalk.hardware.faults.DrillBus`."""
    hw = cfg.hardware
    if name == "mock":
        from exowalk.hardware.bus import MockBus

        bus = MockBus(hw.period, q0=q0, inertia=0.1, damping=2.0)
    elif name == "sim":
        from exowalk.hardware.sim_backend import SimBus

        bus = SimBus(cfg, q0=q0)
    elif name == "canopen":
        from exowalk.hardware.canopen_transport import CanopenBus

        bus = CanopenBus(hw, q0=q0, plant_cfg=cfg)  # simulated drives carry the MuJoCo leg
    elif name == "ethercat":
        from exowalk.hardware.ethercat_transport import EthercatBus

        bus = EthercatBus(hw)
    else:
        raise ExowalkError("--backend", f"unknown backend {name!r}; known: {', '.join(BACKENDS)}")
    bus.open()
    if hw.sim_faults:
        from exowalk.hardware.faults import with_drills

        try:
            bus = with_drills(bus, hw)
        except BaseException:
            bus.close()
            raise
    return bus


def synthetic_trajectory(period: float = 5.2, dt: float = 0.001, cycles: int = 2) -> JointTrajectory:
    """A smooth periodic stand-in gait (hip +-15 deg, knee 5..45 deg, roll +-3 deg)."""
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


def reference_trajectory(cfg: ExowalkConfig) -> tuple[JointTrajectory, str]:
    """The planned gait (``exowalk.planning.plan_gait``), or a synthetic one if the planner is absent."""
    try:
        from exowalk.planning import plan_gait  # type: ignore[attr-defined]
    except ImportError:
        T = 2.0 * cfg.gait.step.T_S * cfg.gait.stretch
        return synthetic_trajectory(T, cfg.hardware.period), "synthetic"
    return plan_gait(cfg).trajectory, "plan_gait"


def standing_pose() -> np.ndarray:
    """Where the mock and sim backends start: legs hanging straight."""
    return np.zeros(N_JOINTS)
