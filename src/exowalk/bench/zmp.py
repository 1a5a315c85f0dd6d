"""Multibody ZMP check benchmark (``exowalk.model.multibody``).

``mbzmp_build_ms``: building the free-floating Pinocchio model from the description;
``mbzmp_50s_10ms_ms`` / ``mbzmp_50s_1ms_ms``: ``multibody_zmp`` on the default 50 s plan every
10 ms (5001 samples, the ``exowalk plan`` default) / every 1 ms (50 001 samples), median wall
time, the plan itself not counted.
"""

from __future__ import annotations

from exowalk.bench.timing import median_ms


def run(quick: bool = False) -> dict:
    from exowalk.config import ExowalkConfig
    from exowalk.model.multibody import multibody_zmp, walking_model
    from exowalk.planning import plan_gait

    cfg = ExowalkConfig()
    plan = plan_gait(cfg)
    wm = walking_model(cfg)
    reps = 3 if quick else 7
    out = {
        "mbzmp_build_ms": round(median_ms(lambda: walking_model(cfg), reps), 3),
        "mbzmp_50s_10ms_ms": round(median_ms(lambda: multibody_zmp(cfg, plan, 0.01, wm=wm), reps), 3),
    }
    if not quick:
        out["mbzmp_50s_1ms_ms"] = round(median_ms(lambda: multibody_zmp(cfg, plan, 0.001, wm=wm), 3), 3)
    return out
