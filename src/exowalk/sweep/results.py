"""``sweep.csv`` and ``sweep.json``: written as the jobs finish, so an interrupted sweep keeps them.

``sweep.csv`` has one row per finished job and joint, plus a ``mean`` row (mean over the six
joints; tick counts summed) — columns ``job``, one column per swept path (the value as it was
given on the command line), ``controller``, ``joint``, ``status``, ``mae_deg``, ``rmse_deg``,
``max_abs_deg``, ``at_limit_ticks``, ``saturated_ticks``, ``wall_s``, ``error``. A job that
failed is one row with ``status = error``, an empty ``joint`` and the error text. Each job's
rows are written in one write and flushed to the disk; floats are written with ``repr``, so
they read back bit for bit. ``--resume`` keeps the jobs whose rows are all there (status ok)
and runs the rest, failed ones included.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import sys
from pathlib import Path

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS

CSV_NAME = "sweep.csv"
JSON_NAME = "sweep.json"
METRIC_COLUMNS = ("mae_deg", "rmse_deg", "max_abs_deg", "at_limit_ticks", "saturated_ticks")
TAIL_COLUMNS = ("status", *METRIC_COLUMNS, "wall_s", "error")
FIXED_COLUMNS = ("job", "controller", "joint", *TAIL_COLUMNS)
ROWS_PER_JOB = len(JOINTS) + 1


def header(paths: tuple[str, ...]) -> list[str]:
    return ["job", *paths, "controller", "joint", *TAIL_COLUMNS]


def param_columns(columns: list[str]) -> list[str]:
    """The swept paths of a sweep.csv header (the columns between ``job`` and ``controller``)."""
    return [c for c in columns if c not in FIXED_COLUMNS]


def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def result_rows(res: dict, paths: tuple[str, ...]) -> list[list[str]]:
    lead = [str(res["job"]), *[res["params"][p] for p in paths], res["controller"]]
    wall = _fmt(float(res.get("wall_s", 0.0)))
    if res.get("status") != "ok":
        return [lead + ["", "error", *[""] * len(METRIC_COLUMNS), wall, res.get("error", "")]]
    rows = []
    for j, v in [*res["joints"].items(), ("mean", res["mean"])]:
        rows.append(lead + [j, "ok", *[_fmt(v[m]) for m in METRIC_COLUMNS], wall, ""])
    return rows


class CsvWriter:
    """Appends each job's rows to sweep.csv and makes them durable before the next job."""

    def __init__(self, path: Path, paths: tuple[str, ...], keep_rows: list[list[str]] | None = None):
        self.path, self.paths = path, paths
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header(paths))
            w.writerows(keep_rows or [])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        self._f = open(path, "a", newline="")

    def write(self, res: dict) -> None:
        buf = io.StringIO()
        csv.writer(buf).writerows(result_rows(res, self.paths))
        self._f.write(buf.getvalue())
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


def read_done(path: Path, paths: tuple[str, ...], controllers_ok=None) -> tuple[set, list[list[str]]]:
    """Jobs complete in an existing sweep.csv: their keys ``(params, controller)`` and rows."""
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError as err:
        raise ExowalkError("--resume", f"cannot read {path}: {err.strerror}") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return set(), []
    want = header(paths)
    if rows[0] != want:
        raise ExowalkError("--resume", f"{path} has columns {','.join(rows[0])}; this sweep writes "
                           f"{','.join(want)} (sweep the same parameters, or use another --out)")
    n_p = len(paths)
    groups: dict[tuple, list[list[str]]] = {}
    for r in rows[1:]:
        if len(r) != len(want) or r[n_p + 3] != "ok":
            continue
        key = (tuple(zip(paths, r[1:1 + n_p])), r[1 + n_p])
        groups.setdefault(key, []).append(r)
    done, keep = set(), []
    for key, rs in groups.items():
        if sorted(r[n_p + 2] for r in rs) == sorted([*JOINTS, "mean"]):
            done.add(key)
            keep.extend(rs)
    return done, keep


def versions(extra: tuple[str, ...] = ()) -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("exowalk", "numpy", "numba", "mujoco", "pin", "pydantic", *extra):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def command_line() -> list[str]:
    return ["exowalk", *sys.argv[1:]] if sys.argv and sys.argv[0].endswith("exowalk") else list(sys.argv)
