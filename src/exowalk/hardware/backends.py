"""Backends by name (``exowalk run --backend NAME``) and the reference the loop follows.

``mock``      :class:`~exowalk.hardware.bus.MockBus`, six independent joints, no I/O;
``sim``       the MuJoCo plant stepped one period per cycle (real time, since the loop is);
``canopen``   CiA-402 drives over CANopen (python-can + canopen); on the ``virtual``
              interface simulated drives answer (``hardware.canopen.simulate_drives``);
``ethercat``  CiA-402 drives over EtherCAT (CoE) with pysoem (optional extra).
"""

from __future__ import annotations

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.errors import ExowalkError
from exowalk.joints import N_JOINTS
from exowalk.reference import JointTrajectory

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


def reference_trajectory(cfg: ExowalkConfig) -> tuple[JointTrajectory, str]:
    """The planned gait (``exowalk.planning.plan_gait``) and where it came from."""
    from exowalk.planning import plan_gait

    return plan_gait(cfg).trajectory, "plan_gait"


def standing_pose() -> np.ndarray:
    """Where the mock and sim backends start: legs hanging straight."""
    return np.zeros(N_JOINTS)
