"""Closed-loop speed: a 50 s PD walk on the MuJoCo plant vs the bare MuJoCo step loop.

``sim_realtime_factor``: simulated seconds per wall-clock second of ``simulate`` (the PD
controller at 1 kHz, reference, saturation, disturbances, logging), the planned gait as the
reference. ``sim_vs_bare_mujoco``: that wall time over the wall time of the bare loop
``for k in range(n): mj_step(m, d, n_substeps)`` on the same model with zero torque, in the
same process. Best of ``repeats`` runs each; the first, untimed run loads the numba kernels.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.control.registry import make_controller
from exowalk.sim.loop import simulate
from exowalk.sim.plant import MujocoPlant


def _trajectory(cfg: ExowalkConfig):
    from exowalk.planning import plan_gait

    return plan_gait(cfg).trajectory


def run(quick: bool = False) -> dict:
    cfg = ExowalkConfig()
    duration = 10.0 if quick else 50.0
    repeats = 1 if quick else 3
    traj = _trajectory(cfg)
    simulate(cfg, make_controller("pd", cfg, traj), traj, duration=0.05)  # warm-up (numba cache)
    closed = min(
        simulate(cfg, make_controller("pd", cfg, traj), traj, duration=duration).wall_s for _ in range(repeats)
    )
    plant = MujocoPlant(cfg, horizon=duration)
    n, nsub = int(round(duration * cfg.control.rate_hz)), plant.n_substeps
    m, d = plant.model, plant.data
    bare = np.inf
    for _ in range(repeats):
        plant.reset(traj.q[0])
        t0 = time.perf_counter()
        for _k in range(n):
            mujoco.mj_step(m, d, nsub)
        bare = min(bare, time.perf_counter() - t0)
    return {
        "sim_realtime_factor": duration / closed,
        "sim_vs_bare_mujoco": closed / bare,
        "sim_closed_loop_us_per_tick": closed / n * 1e6,
        "sim_bare_mujoco_us_per_tick": bare / n * 1e6,
        "sim_duration_s": duration,
    }
