"""Writing a plan: ``trajectory.csv``, ``plan.csv`` and ``plan.json`` (DESIGN.md contracts).

- ``trajectory.csv``: ``t``, ``q_<j>``, ``dq_<j>``, ``ddq_<j>`` per joint (rad, rad/s, rad/s^2);
- ``plan.csv``: ``t`` and the columns of :data:`exowalk.planning.gait.PLAN_COLUMNS` (m);
- ``plan.json``: omega, period_s, stretch, dt, phases, footsteps, geometry, joint ranges.

All times are seconds of the stretched trajectory.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.planning.gait import GaitPlan


def _write_csv(path: Path, names: list[str], cols: list[np.ndarray]) -> None:
    data = np.column_stack(cols)
    with open(path, "w", newline="") as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.10g")


def trajectory_columns(plan: GaitPlan) -> tuple[list[str], list[np.ndarray]]:
    tr = plan.trajectory
    names = ["t"]
    cols = [tr.t]
    for prefix, arr in (("q", tr.q), ("dq", tr.dq), ("ddq", tr.ddq)):
        for i, j in enumerate(JOINTS):
            names.append(f"{prefix}_{j}")
            cols.append(arr[:, tr.column(j)] if tr.joints != JOINTS else arr[:, i])
    return names, cols


def write_plan(plan: GaitPlan, out_dir: str | Path) -> None:
    """Write the three plan files into ``out_dir`` (created if missing), as ``exowalk plan``.

    Parameters
    ----------
    plan : GaitPlan
        From :func:`plan_gait`.
    out_dir : str or Path
        Folder; gets ``trajectory.csv`` (``t``, ``q_<j>``, ``dq_<j>``, ``ddq_<j>`` in s, rad,
        rad/s, rad/s^2), ``plan.csv`` (COM, DCM, ZMP, pelvis, hips, ankles [m]) and
        ``plan.json`` (DESIGN.md's contracts).

    Returns
    -------
    None

    Raises
    ------
    ExowalkError
        If the folder cannot be created.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ExowalkError("--out", f"cannot create {out}: {err.strerror}") from None
    names, cols = trajectory_columns(plan)
    _write_csv(out / "trajectory.csv", names, cols)
    pn = list(plan.signals)
    _write_csv(out / "plan.csv", pn, [plan.signals[c] for c in pn])
    (out / "plan.json").write_text(json.dumps(plan.meta, indent=2, allow_nan=False) + "\n")
