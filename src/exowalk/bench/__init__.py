"""Benchmarks behind ``exowalk bench``: each module of ``MODULES`` has ``run(quick) -> dict``
returning figures whose keys carry their unit (``plan_50s_ms``, ``arc_step_us_p99`` ...)."""

from __future__ import annotations

import importlib

MODULES: list[str] = []  # e.g. "exowalk.bench.planning"; each area adds its own line
MODULES.append("exowalk.bench.control")
MODULES.append("exowalk.bench.sim")
MODULES.append("exowalk.bench.planning")
MODULES.append("exowalk.bench.loop")
MODULES.append("exowalk.bench.zmp")
MODULES.append("exowalk.bench.sweep")


def run_all(quick: bool = False, only: list[str] | None = None) -> dict:
    figures: dict = {}
    for name in MODULES:
        short = name.rsplit(".", 1)[-1]
        if only and short not in only:
            continue
        figures.update(importlib.import_module(name).run(quick=quick))
    return figures
