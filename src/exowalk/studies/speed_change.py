"""A walk through a change of speed: the gait slows by ``k`` after ``switch`` cycles.

The reference is a ``SpeedSchedule`` of the plan (the first ``switch`` cycles at the plan's
period T, then ``after`` cycles of k T); the walk lasts t_0 + switch T + after k T (+ 10 ms),
t_0 the start of the repeated cycle. The periodic disturbance D either follows the gait
(``gait_locked``: D at the time the original-speed gait would be at the same phase, t_gait = t
before the switch and t_sw + (t - t_sw) / k after it; Assumption 1 for a gait of changing speed)
or keeps the clock's period (the plant's default), which no gait-indexed memory can learn. The
rows are the mean over the joints of the RMSE [deg] in each cycle's window.
"""

from __future__ import annotations

import numpy as np


def speed_change_rows(cfg, traj, name: str, seed, *, gait_locked: bool, memory: str, k: float = 1.25,
                      switch: int = 4, after: int = 4, controller=None) -> list[dict]:
    """Mean RMSE per gait cycle of ``name`` (or of ``controller``, labelled ``memory``) when the
    walk slows by ``k`` after ``switch`` cycles.

    ``gait_locked``: the periodic disturbance D follows the gait (D at the time the original-
    speed gait would be at the same phase; Assumption 1 for a gait of changing speed), else it
    keeps the clock's period (the plant's default), which no gait-indexed memory can learn."""
    from exowalk.control.registry import make_controller
    from exowalk.model.disturbances import periodic
    from exowalk.planning.trajectory import SpeedSchedule
    from exowalk.sim.loop import simulate
    from exowalk.sim.plant import MujocoPlant

    sched = SpeedSchedule(traj, k, switch)
    dur = traj.periodic_start + switch * traj.period + after * k * traj.period + 0.01
    dt = 1.0 / cfg.control.rate_hz
    s = cfg.plant.seed if seed is None else int(seed)
    plant = MujocoPlant(cfg, seed=s, horizon=dur, gait_period=traj.period)
    if gait_locked and cfg.plant.disturbance.enabled:
        t = np.arange(plant.dist_periodic.shape[0]) * dt
        t_sw = traj.periodic_start + switch * traj.period
        t_gait = np.where(t < t_sw, t, t_sw + (t - t_sw) / k)
        plant.dist_periodic[:] = periodic(t_gait, traj.period, cfg.plant.disturbance)
        plant._dist[:] = plant.dist_periodic + plant.dist_nonperiodic
    ctl = make_controller(name, cfg, traj) if controller is None else controller
    log = simulate(cfg, ctl, sched, duration=dur, seed=s, plant=plant)
    e = np.rad2deg(log.q - log.qd)
    edges = [traj.periodic_start + c * traj.period for c in range(switch + 1)]
    edges += [edges[-1] + c * k * traj.period for c in range(1, after + 1)]
    rows = []
    for c in range(len(edges) - 1):
        sel = (log.t >= edges[c]) & (log.t < edges[c + 1])
        rows.append({"disturbance": "gait-locked" if gait_locked else "clock", "memory": memory,
                     "cycle": c + 1, "t_start": edges[c],
                     "mean_rmse_deg": float(np.sqrt((e[sel] ** 2).mean(axis=0)).mean()),
                     "period_s": traj.period if c < switch else k * traj.period})
    return rows


