"""Write a :class:`~exowalk.sim.loop.SimLog` as ``log.csv`` + ``metrics.json`` (DESIGN.md).

``log.csv`` columns: ``t``; per joint ``q_<j>``, ``dq_<j>``, ``qd_<j>``, ``dqd_<j>``,
``tau_<j>`` (applied, after saturation), ``tau_cmd_<j>`` (before), ``dist_<j>`` (D) and
``distd_<j>`` (D_d); then each controller signal: arrays of six as ``<name>_<j>``
(e.g. ``phi_lhp``, ``qhat2_lhp``), scalars as ``<name>``, other sizes ``<name>_<i>``.
Angles in rad, torques in N m. ``metrics.json``: ``controller``, ``joints.<j>.mae_deg /
rmse_deg / max_abs_deg / saturated_ticks / per_cycle``, seed, duration, limits,
``start_unix_s`` (the wall clock at the first tick, UNIX seconds: what ``exowalk export``
stamps the messages from, :mod:`exowalk.io.ros`).

The log hands its data up: this module writes the columns, and ``metrics.json`` only as it is
given (computed above the simulation by :func:`exowalk.analysis.metrics.of_log`; the public
``exowalk.write_log``, :func:`exowalk.studies.simulation.write_walk`, computes and writes both).

``fmt`` (``exowalk simulate --log-format``): ``csv`` (default) writes ``log.csv`` with the
fast, byte-identical writer of :mod:`exowalk.io.tables` (floats ``%.10g``); ``parquet`` writes
``log.parquet`` (same columns, float64 exactly) instead; ``both`` writes both.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.io.tables import LOG_FORMATS, write_csv, write_parquet
from exowalk.sim.loop import SimLog


def log_columns(log: SimLog) -> dict[str, np.ndarray]:
    """The log's columns, in ``log.csv``'s order, as 1-D arrays (views where possible)."""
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
    cols.update(log.plant_columns)  # the ground plant's columns (sim/ground.py), if any
    return cols


def log_frame(log: SimLog):
    """The log as a pandas DataFrame (the columns of ``log.csv``)."""
    import pandas as pd

    return pd.DataFrame(log_columns(log))


def write_log(log: SimLog, out_dir: str | Path, fmt: str = "csv",
              metrics: dict | None = None) -> tuple[Path, Path | None]:
    """Write the log (``fmt``: csv, parquet or both) and, when given, ``metrics.json`` into ``out_dir``.

    What ``exowalk simulate`` writes (DESIGN.md's contract; the columns are this module's).

    Parameters
    ----------
    log : SimLog
        From :func:`simulate`.
    out_dir : str or Path
        Folder (created if missing).
    fmt : {"csv", "parquet", "both"}, default "csv"
        ``log.csv`` (t [s], q [rad], dq [rad/s], qd, dqd, tau, tau_cmd, dist, distd [N m]
        per joint, then the controller's signals), ``log.parquet`` (same columns), or both.
    metrics : dict, optional
        metrics.json's content (``exowalk.analysis.metrics.of_log(log)``); None: no
        metrics.json is written (a stale one is removed).

    Returns
    -------
    tuple
        The log's path (``log.csv`` unless ``fmt="parquet"``) and metrics.json's (MAE / RMSE
        per joint [deg], Section IV-B), None when ``metrics`` is None.
    """
    if fmt not in LOG_FORMATS:
        raise ExowalkError("--log-format", f"must be one of {', '.join(LOG_FORMATS)}, got {fmt!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = log_columns(log)
    path = out / "log.csv"
    for stale in ("log.csv", "log.parquet"):  # a rerun in another format leaves no old log behind
        if (out / stale).exists():
            (out / stale).unlink()
    if fmt in ("parquet", "both"):
        path = write_parquet(cols, out / "log.parquet")
    if fmt in ("csv", "both"):
        path = write_csv(cols, out / "log.csv")
    mpath = out / "metrics.json"
    if metrics is None:
        if mpath.exists():  # not this log's
            mpath.unlink()
        return path, None
    mpath.write_text(json.dumps(metrics, indent=2) + "\n")
    return path, mpath
