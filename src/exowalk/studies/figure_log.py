"""The report's copy of a walk's log: every ``every``-th tick of the columns the figures draw.

A 50 s walk on the ground logs about 80 MB at 1 kHz; the report's figures (the floor's, the
wearer's) draw ``t``, ``q_``, ``qd_``, ``tau_`` (drive and wearer; not ``tau_cmd_``) and the ground
and insole columns (``grf_``, ``cop_``, ``support_``, ``pelvis_``, ``sole_``, ``zmp_plan_``,
``contact_``), which at every 10th tick (100 Hz) are about 3 MB. ``metrics.json`` beside it is
of the full 1 kHz walk, and its ``log`` object says what the log holds and how to get the full one.
"""

from __future__ import annotations

import json
from pathlib import Path

FIGURE_EVERY = 10  # the report's logs: every 10th tick (100 Hz)
FIGURE_PREFIXES = ("q_", "qd_", "tau_", "grf_", "cop_", "support_", "pelvis_", "sole_", "zmp_plan_", "contact_")


def write_figure_log(log, out, metrics: dict, every: int = FIGURE_EVERY) -> Path:
    """The report's copy of a walk in ``out``: ``metrics.json`` (of the full 1 kHz walk) and a
    ``log.csv`` of every ``every``-th tick with the columns the figures draw (``t``, ``q_``, ``qd_``,
    ``tau_`` (drive and wearer), the ground and insole columns): 3 MB instead of 80 MB for 50 s.
    metrics.json's ``log`` says so; ``exowalk simulate --plant ground`` writes the full log."""
    from exowalk.io.tables import write_csv
    from exowalk.sim.log import log_columns

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = {k: v[::every] for k, v in log_columns(log).items()
            if k == "t" or (k.startswith(FIGURE_PREFIXES) and not k.startswith("tau_cmd_"))}
    path = write_csv(cols, out / "log.csv")
    meta = {**metrics, "log": {"every_ticks": int(every), "columns": "the figures' only",
                               "full_log": "exowalk simulate --plant ground --config (this walk's config)"}}
    (out / "metrics.json").write_text(json.dumps(meta, indent=2) + "\n")
    return path
