"""The speed of exowalk, measured: what ``exowalk bench`` prints (:mod:`exowalk.bench`).

Each area (``planning``, ``zmp``, ``control``, ``sim``, ``loop``, ``sweep``, ``reproduce``) is a
module of :data:`exowalk.bench.MODULES` whose ``run(quick)`` returns figures keyed with their
unit (``plan_50s_ms``, ``arc_step_us_p99``, ``reproduce_s`` ...). The default run leaves out the
areas that take minutes (``reproduce``: only with ``--only reproduce``).
"""

from __future__ import annotations

from exowalk.errors import ExowalkError


def areas() -> list[str]:
    """The names ``--only`` accepts."""
    from exowalk.bench import MODULES

    return [m.rsplit(".", 1)[-1] for m in MODULES]


def run_benchmarks(quick: bool = False, only: list[str] | None = None) -> dict:
    """The figures of every area (or of ``only``); ``quick``: fewer repetitions."""
    from exowalk.bench import run_all

    known = areas()
    for o in only or []:
        if o not in known:
            raise ExowalkError("--only", f"unknown area {o!r}; known: {sorted(known)}")
    return run_all(quick=quick, only=only)
