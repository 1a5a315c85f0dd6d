"""Closed-loop speed: a 50 s PD walk on the MuJoCo plant vs the bare MuJoCo step loop.

``sim_realtime_factor``: simulated seconds per wall-clock second of ``simulate`` (the PD
controller at 1 kHz, reference, saturation, disturbances, logging), the planned gait as the
reference. ``sim_vs_bare_mujoco``: that wall time over the wall time of the bare loop
``for k in range(n): mj_step(m, d, n_substeps)`` on the same model with zero torque, in the
same process. Best of ``repeats`` runs each; the first, untimed run loads the numba kernels.

``simulate_cli_50s_s``: wall time of the whole command ``exowalk simulate --controller arc
--duration 50`` in a fresh interpreter (imports, plan, simulation, ``log.csv``, metrics and
Figs. 7-10) with the preparation (plan, model design, D_d) read from the disk cache of
``exowalk.sim.prepare``, best of ``repeats`` (1 in ``--quick``); ``simulate_cli_50s_cold_s``:
the first run, on an empty cache (it computes and stores them). Both over the bare ``mj_step``
loop over the same 50 s: ``simulate_cli_vs_bare_mujoco`` (issue 11's goal: at most 3) and
``simulate_cli_cold_vs_bare_mujoco``. The cache is a temporary folder of the bench's own.

``sim_ground_realtime_factor``: the same for the ground plant (``plant.condition = "ground"``,
contact-rich: soles on the floor, crutches, the ground log and metrics), PD over 50 s with
the crutch spring stiff enough that the walk lasts (``plant.ground.crutch.load_at_fall = 1``;
with the default spring PD falls within 5 s, docs/interpretation.md); ``sim_ground_duration_s``
is what was simulated (less after a fall), ``sim_ground_vs_bare_mujoco`` the ratio to the
bare ``mj_step`` loop on the ground model standing. ``sim_ground_1ms_realtime_factor`` (and
``_us_per_tick``, ``_fell``): the same walk with ``plant.timestep = 0.001`` (one MuJoCo step per
control period instead of two; the contact's 5 ms time constant still spans 5 steps; on the
default ARC walk the ground metrics agree with 0.5 ms to 0.5 %, docs/interpretation.md).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from exowalk.analysis.metrics import of_log
from exowalk.config import ExowalkConfig
from exowalk.control.registry import make_controller
from exowalk.sim.loop import simulate
from exowalk.sim.plant import MujocoPlant


def _trajectory(cfg: ExowalkConfig):
    from exowalk.planning import plan_gait

    return plan_gait(cfg).trajectory


def _bare_mujoco_s(cfg: ExowalkConfig, traj, duration: float, repeats: int) -> float:
    plant = MujocoPlant(cfg, horizon=duration)
    n, nsub = int(round(duration * cfg.control.rate_hz)), plant.n_substeps
    best = np.inf
    for _ in range(repeats):
        plant.reset(traj.q[0])
        t0 = time.perf_counter()
        for _k in range(n):
            mujoco.mj_step(plant.model, plant.data, nsub)
        best = min(best, time.perf_counter() - t0)
    return best


def simulate_cli(quick: bool = False) -> dict:
    """``simulate_cli_50s_s`` (cached preparation), ``simulate_cli_50s_cold_s`` (empty cache) and
    their ratios to the bare MuJoCo loop over the same 50 s."""
    import os
    import subprocess
    import sys
    import tempfile

    repeats = 1 if quick else 3
    walls = []
    with tempfile.TemporaryDirectory(prefix="exowalk-bench-") as tmp:
        env = {**os.environ, "EXOWALK_CACHE_DIR": os.path.join(tmp, "cache")}
        for _ in range(repeats + 1):  # the first on the empty cache
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "exowalk", "simulate", "--controller", "arc", "--duration", "50",
                            "--out", os.path.join(tmp, "out")], check=True, capture_output=True, env=env)
            walls.append(time.perf_counter() - t0)
    cold, best = walls[0], min(walls[1:])
    cfg = ExowalkConfig()
    bare = _bare_mujoco_s(cfg, _trajectory(cfg), 50.0, repeats)
    return {"simulate_cli_50s_s": best, "simulate_cli_vs_bare_mujoco": best / bare,
            "simulate_cli_50s_cold_s": cold, "simulate_cli_cold_vs_bare_mujoco": cold / bare}


def ground(quick: bool = False, timestep: float | None = None, prefix: str = "sim_ground") -> dict:
    """``sim_ground_realtime_factor`` and its companions (see the module docstring); with
    ``timestep`` the MuJoCo step of that run (``plant.timestep``), keys ``prefix_*``."""
    from exowalk.config import config_from_dict
    from exowalk.planning import plan_gait
    from exowalk.sim.ground import GroundPlant

    plant = {"condition": "ground", "ground": {"crutch": {"load_at_fall": 1.0}}}
    if timestep is not None:
        plant["timestep"] = timestep
    cfg = config_from_dict({"plant": plant})
    duration = 10.0 if quick else 50.0
    repeats = 1 if quick else 2
    plan = plan_gait(cfg)
    traj = plan.trajectory
    simulate(cfg, make_controller("pd", cfg, traj), traj, duration=0.05, plan=plan)  # warm-up
    logs = [simulate(cfg, make_controller("pd", cfg, traj), traj, duration=duration, plan=plan) for _ in range(repeats)]
    best = min(logs, key=lambda lg: lg.wall_s / lg.duration)
    n = int(round(best.duration * cfg.control.rate_hz))
    if timestep is not None:
        return {f"{prefix}_realtime_factor": best.realtime_factor, f"{prefix}_us_per_tick": best.wall_s / n * 1e6,
                f"{prefix}_fell": bool(of_log(best)["ground"]["fell"])}
    t = np.arange(2) * 1e-3
    from exowalk.sim.ground import pelvis_table

    plant = GroundPlant(cfg, pelvis_table(plan, t), horizon=2e-3)
    plant.reset(traj.q[0])
    t0 = time.perf_counter()
    for _k in range(n):
        mujoco.mj_step(plant.model, plant.data, plant.n_substeps)
    bare = time.perf_counter() - t0
    return {
        "sim_ground_realtime_factor": best.realtime_factor,
        "sim_ground_duration_s": best.duration,
        "sim_ground_fell": bool(of_log(best)["ground"]["fell"]),
        "sim_ground_us_per_tick": best.wall_s / n * 1e6,
        "sim_ground_vs_bare_mujoco": best.wall_s / bare,
    }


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
        **ground(quick),
        **ground(quick, timestep=0.001, prefix="sim_ground_1ms"),
        **simulate_cli(quick),
    }
