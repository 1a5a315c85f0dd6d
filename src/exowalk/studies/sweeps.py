"""Sweeps judged: the grid of ``exowalk sweep`` and the ground walk's grid of ``exowalk
ground-sweep``, their arguments and the tables the commands print.

``exowalk sweep`` (:mod:`exowalk.sweep`): each ``--param PATH=V1,V2,...`` is an axis, ``--seed
0,1,2`` one over ``plant.seed``; every point of their product walks each controller; the table
is the mean RMSE over the joints [deg] per point and controller (:func:`sweep_table`).

``exowalk ground-sweep`` (:mod:`exowalk.sweep.ground`): crutch weight support shares x strides
``gait.step.L_S`` (x hip roll drives' torque limits, x heel lifts), each controller walking on
the ground at every point, issue 9's targets judged there; ``what_it_takes.csv`` per
controller and target the least support (then the weakest hip roll drive, the least heel lift,
the longest stride) that meets it (:func:`takes_table`). A hip roll drive is given in N m or as
a multiple of the configured drive's limit (``1.5x``; :func:`hip_rolls`).
"""

from __future__ import annotations

from pathlib import Path

from exowalk.errors import ExowalkError


def parse_axes(params: list[str] | None, seed: str | None) -> list:
    """The axes of ``--param`` (each ``PATH=V1,V2``) and ``--seed`` (an axis over plant.seed)."""
    from exowalk.sweep import parse_param, parse_seeds

    axes = [parse_param(p) for p in (params or [])]
    if seed is not None:
        if any(a.path == "plant.seed" for a in axes):
            raise ExowalkError("--seed", "plant.seed is already swept by --param")
        axes.append(parse_seeds(seed))
    if not axes:
        raise ExowalkError("--param", "give at least one --param PATH=V1,V2,... (or --seed)")
    return axes


def parse_controllers(text: str) -> tuple[str, ...]:
    """``--controllers pd,arc``: known names, at least one (:func:`exowalk.sweep.grid.parse_controllers`)."""
    from exowalk.sweep.grid import parse_controllers as parse

    return parse(text)


def run_sweep(cfg, axes, controllers, folder: Path, **kw):
    """:func:`exowalk.sweep.run_sweep` (the grid's jobs on a backend, ``sweep.csv`` / ``sweep.json``)."""
    from exowalk.sweep import run_sweep as run

    return run(cfg, axes, controllers, folder, **kw)


def sweep_table(csv_path: Path) -> tuple[list[str], list[str], list[list[str]]]:
    """Mean RMSE [deg] over the joints: (the swept parameters, the controllers, one row per
    point: its values, then a cell per controller, ``failed`` where the job failed, ``-`` where
    it did not run)."""
    import pandas as pd

    from exowalk.sweep.results import param_columns

    df = pd.read_csv(csv_path, dtype=str, keep_default_na=False)
    params = param_columns(list(df.columns))
    ctrls = list(dict.fromkeys(df["controller"]))
    keys = list(dict.fromkeys(tuple(r) for r in df[params].itertuples(index=False))) if params else [()]
    rows = []
    for key in keys:
        sel = df
        for p, v in zip(params, key):
            sel = sel[sel[p] == v]
        cells = []
        for c in ctrls:
            s = sel[sel["controller"] == c]
            m = s[s["joint"] == "mean"]
            if len(m):
                cells.append(f"{float(m['rmse_deg'].iloc[0]):.4f}")
            elif (s["status"] == "error").any():
                cells.append("failed")
            else:
                cells.append("-")
        rows.append([*key, *cells])
    return params, ctrls, rows


def sweep_figure(csv_path: Path, png: Path):
    """``sweep.png``: mean RMSE against the first swept parameter (None when nothing to draw)."""
    from exowalk.analysis.figures_sweep import sweep_figure as draw

    return draw(csv_path, png)


def floats(text: str | None, default: tuple, name: str, lo: float, hi: float) -> tuple[float, ...]:
    """A comma list of numbers in [lo, hi] for the option ``name`` (``default`` when not given)."""
    if text is None:
        return default
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ExowalkError(name, f"must be comma-separated numbers, got {text!r}") from None
    if not vals:
        raise ExowalkError(name, "no value given")
    for v in vals:
        if not (lo <= v <= hi):
            raise ExowalkError(name, f"values must lie in [{lo:g}, {hi:g}], got {v:g}")
    return vals


def hip_rolls(text: str | None, cfg) -> tuple[float, ...] | None:
    """``--hip-roll-torque``: N m, or multiples of the drive's hip roll limit (``1x,1.5x``), each in [1, 1000] N m."""
    if text is None:
        return None
    from exowalk.sweep.ground import hip_roll_limit

    base = hip_roll_limit(cfg)
    name = "--hip-roll-torque"
    out = []
    for tok in (t.strip() for t in text.split(",")):
        if not tok:
            continue
        factor = tok.lower().endswith("x")
        try:
            v = float(tok[:-1] if factor else tok)
        except ValueError:
            raise ExowalkError(name, f"must be comma-separated torques [N m] or multiples like 1.5x, got {text!r}") \
                from None
        v = v * base if factor else v
        if not (1.0 <= v <= 1000.0):
            raise ExowalkError(name, f"torques must lie in [1, 1000] N m, got {v:g}")
        out.append(v)
    if not out:
        raise ExowalkError(name, "no value given")
    return tuple(out)


def ground_grid_defaults() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``exowalk ground-sweep``'s default supports and strides."""
    from exowalk.sweep import ground as gs

    return gs.SHARES, gs.STEPS


def check_workers(workers: int | None) -> None:
    """``--workers``: at least one process."""
    from exowalk.sweep.runner import check_backend

    check_backend("process", workers)


def run_ground_sweep(cfg, folder: Path, controllers, shares, steps, **kw) -> list[dict]:
    """:func:`exowalk.sweep.ground.run_ground_sweep` (one row per point and controller)."""
    from exowalk.sweep.ground import run_ground_sweep as run

    return run(cfg, folder, controllers, shares, steps, **kw)


def takes_table(folder: Path) -> list[list[str]]:
    """``what_it_takes.csv`` as rows of (controller, target, met, at, value): ``met``, ``NOT met
    (best point)`` or ``-`` (nothing judged)."""
    import pandas as pd

    from exowalk.sweep.ground import TAKES_NAME

    takes = pd.read_csv(Path(folder) / TAKES_NAME, keep_default_na=False, na_values=[""]).to_dict("records")
    out = []
    for r in takes:  # as written (what_it_takes of the rows, the swept axes named)
        met = "-" if pd.isna(r["met"]) else ("met" if str(r["met"]) == "True" else "NOT met (best point)")
        out.append([r["controller"], r["target"], met, r["point"], r["value"]])
    return out


def ground_files(folder: Path) -> tuple[Path, Path]:
    """``ground_sweep.csv`` and ``what_it_takes.csv`` in ``folder``."""
    from exowalk.sweep.ground import CSV_NAME, TAKES_NAME

    return Path(folder) / CSV_NAME, Path(folder) / TAKES_NAME


def ground_sweep_figure(folder: Path) -> Path:
    """``ground_sweep.png`` from ``ground_sweep.csv`` (:func:`exowalk.analysis.figures_ground.sweep_figure`)."""
    from exowalk.analysis.figures_ground import sweep_figure as draw

    csv, _ = ground_files(folder)
    return draw(csv, Path(folder) / "ground_sweep.png")
