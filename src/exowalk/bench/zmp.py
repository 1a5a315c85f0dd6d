"""Multibody ZMP check benchmark (``exowalk.model.multibody``).

``mbzmp_build_ms``: building the free-floating Pinocchio model from the description;
``mbzmp_50s_10ms_ms`` / ``mbzmp_50s_1ms_ms``: ``multibody_zmp`` on the default 50 s plan every
10 ms (5001 samples, the ``exowalk plan`` default) / every 1 ms (50 001 samples), median wall
time, the plan itself not counted.
"""

from __future__ import annotations

import time


def _median_ms(fn, reps: int) -> float:
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return 1e3 * ts[len(ts) // 2]


def run(quick: bool = False) -> dict:
    from exowalk.config import ExowalkConfig
    from exowalk.model.multibody import multibody_zmp, walking_model
    from exowalk.planning import plan_gait

    cfg = ExowalkConfig()
    plan = plan_gait(cfg)
    wm = walking_model(cfg)
    reps = 3 if quick else 7
    out = {
        "mbzmp_build_ms": round(_median_ms(lambda: walking_model(cfg), reps), 3),
        "mbzmp_50s_10ms_ms": round(_median_ms(lambda: multibody_zmp(cfg, plan, 0.01, wm=wm), reps), 3),
    }
    if not quick:
        out["mbzmp_50s_1ms_ms"] = round(_median_ms(lambda: multibody_zmp(cfg, plan, 0.001, wm=wm), 3), 3)
    return out
