"""Write a :class:`~exowalk.sim.loop.SimLog` as ``log.csv`` + ``metrics.json`` (DESIGN.md).

``log.csv`` columns: ``t``; per joint ``q_<j>``, ``dq_<j>``, ``qd_<j>``, ``dqd_<j>``,
``tau_<j>`` (applied, after saturation), ``tau_cmd_<j>`` (before), ``dist_<j>`` (D) and
``distd_<j>`` (D_d); then each controller signal: arrays of six as ``<name>_<j>``
(e.g. ``phi_lhp``, ``qhat2_lhp``), scalars as ``<name>``, other sizes ``<name>_<i>``.
Angles in rad, torques in N m. ``metrics.json``: ``controller``, ``joints.<j>.mae_deg /
rmse_deg / max_abs_deg / saturated_ticks / per_cycle``, seed, duration, limits.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from exowalk.sim.loop import SimLog


def log_frame(log: SimLog) -> pd.DataFrame:
    cols: dict[str, np.ndarray] = {"t": log.t}
    for prefix, arr in (
        ("q", log.q), ("dq", log.dq), ("qd", log.qd), ("dqd", log.dqd),
        ("tau", log.tau), ("tau_cmd", log.tau_cmd),
        ("dist", log.dist_periodic), ("distd", log.dist_nonperiodic),
    ):
        for i, j in enumerate(log.joints):
            cols[f"{prefix}_{j}"] = arr[:, i]
    for name, arr in log.signals.items():
        a = np.asarray(arr)
        if a.ndim == 1:
            cols[name] = a
        elif a.shape[1] == len(log.joints):
            for i, j in enumerate(log.joints):
                cols[f"{name}_{j}"] = a[:, i]
        else:
            for i in range(a.shape[1]):
                cols[f"{name}_{i}"] = a[:, i]
    return pd.DataFrame(cols)


def write_log(log: SimLog, out_dir: str | Path) -> tuple[Path, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "log.csv"
    log_frame(log).to_csv(csv, index=False, float_format="%.10g")
    mpath = out / "metrics.json"
    mpath.write_text(json.dumps(log.metrics(), indent=2) + "\n")
    return csv, mpath
