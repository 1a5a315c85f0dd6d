"""Benchmarks behind ``exowalk bench``: each module of ``MODULES`` has ``run(quick) -> dict``
returning figures whose keys carry their unit (``plan_50s_ms``, ``arc_step_us_p99`` ...)."""

from __future__ import annotations

import importlib

# In data-flow order: planning, the multibody check, the controller, the closed loop, the
# real-time loop, sweeps.
MODULES: list[str] = [
    "exowalk.bench.planning",
    "exowalk.bench.zmp",
    "exowalk.bench.control",
    "exowalk.bench.sim",
    "exowalk.bench.loop",
    "exowalk.bench.sweep",
    "exowalk.bench.sessions",  # only with --only sessions (minutes)
    "exowalk.bench.reproduce",  # only with --only reproduce (minutes)
]


def run_all(quick: bool = False, only: list[str] | None = None) -> dict:
    figures: dict = {}
    for name in MODULES:
        short = name.rsplit(".", 1)[-1]
        if only and short not in only:
            continue
        mod = importlib.import_module(name)
        if not only and not getattr(mod, "DEFAULT", True):
            continue
        figures.update(mod.run(quick=quick))
    return figures
