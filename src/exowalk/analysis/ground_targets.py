"""Issue 9's targets for a walk on the ground, and what a walk takes to meet them.

A walk is judged from its ``metrics.json`` (the ``ground`` object and the per-joint RMSE of
:meth:`~exowalk.sim.loop.SimLog.metrics`):

============  ===========================================================================
target        met when
============  ===========================================================================
no_fall       ``ground.fell`` is false (the pelvis stayed within 0.15 m of its plan and
              nothing but the soles touched the floor)
crutch_load   ``crutch_load_mean_bw`` <= 0.10 and ``crutch_load_peak_bw`` <= 0.25
cop_inside    ``cop_inside_share`` >= 0.99 (of the plan's single support)
at_limit      ``at_limit_share`` < 0.01 (ticks with a joint's torque at the drive's limit)
peak_speed    the largest ``peak_speed_rad_s`` <= ``speed_limit_rad_s``
vs_pd         the mean RMSE of the four pitch joints <= 1/3 of PD's at the same point;
              judged (True / False) only when both walks lasted the whole walk, else None
============  ===========================================================================

:func:`what_it_takes` reads a sweep of such walks (one row per point and controller, as
``ground_sweep.csv``) and says, for each controller and target, the *least* point of the
sweep that meets it: the smallest constant weight support share on the crutches
(``plant.ground.crutch.weight_support``, what the arms carry), among equal shares the weakest
hip roll drive (``hip_roll_limit_nm``, when the sweep varies the drive: the least change of the
hardware), then the least heel lift (``gait.heel_lift``, when the sweep varies it), and then the
longest step (``gait.step.L_S``, the least change of the gait). A target that no point of the
sweep meets is said so, with the best value the sweep saw (on a walk that did not fall, if
there is one). Nothing here guesses: every
answer is a run of the sweep.
"""

from __future__ import annotations

import math

import numpy as np

TARGETS = {"crutch_mean": 0.10, "crutch_peak": 0.25, "cop_inside": 0.99, "at_limit": 0.01, "ratio": 1.0 / 3.0}
PITCH = ("lhp", "lkp", "rhp", "rkp")
TARGET_NAMES = ("no_fall", "crutch_load", "cop_inside", "at_limit", "peak_speed", "vs_pd")
TARGET_TEXT = {
    "no_fall": "no fall",
    "crutch_load": "crutch load mean <= 10 %, peak <= 25 % of W",
    "cop_inside": "CoP inside the stance foot >= 99 % of single support",
    "at_limit": "torque at the drive limit < 1 % of ticks",
    "peak_speed": "peak joint speed within the drive's",
    "vs_pd": "learning controller <= 1/3 of PD's pitch RMSE",
}
SHARE = "plant.ground.crutch.weight_support"
STEP = "gait.step.L_S"
HIP_ROLL = "hip_roll_limit_nm"  # the torque limit of both hip roll drives at a point [N m]
HEEL = "gait.heel_lift"


def pitch_rmse(m: dict) -> float:
    """Mean RMSE [deg] of the hip and knee pitch joints (the stance-loaded ones)."""
    return float(np.mean([m["joints"][j]["rmse_deg"] for j in PITCH]))


def peak_speed(g: dict) -> tuple[str | None, float]:
    """The joint with the largest closed-loop peak speed and that speed [rad/s]."""
    pk = g.get("peak_speed_rad_s") or {}
    if not pk:
        return None, math.nan
    j = max(pk, key=pk.get)
    return j, float(pk[j])


def crutch_load_met(mean: float | None, peak: float | None) -> bool:
    """The crutch-load target on a mean and a peak share of the weight."""
    return mean is not None and peak is not None and mean <= TARGETS["crutch_mean"] and peak <= TARGETS["crutch_peak"]


def judge(m: dict, pd: dict | None = None) -> dict[str, bool | None]:
    """Each target of the module docstring for the walk ``m`` (metrics.json as a dict);
    ``pd``: PD's walk at the same point, for ``vs_pd`` (None: not judged)."""
    g = m["ground"]
    cm, cp = g.get("crutch_load_mean_bw"), g.get("crutch_load_peak_bw")
    cop = g.get("cop_inside_share")
    _, spd = peak_speed(g)
    lim = g.get("speed_limit_rad_s")
    out: dict[str, bool | None] = {
        "no_fall": not g["fell"],
        "crutch_load": crutch_load_met(cm, cp),
        "cop_inside": cop is not None and cop >= TARGETS["cop_inside"],
        "at_limit": g["at_limit_share"] < TARGETS["at_limit"],
        "peak_speed": None if lim is None or math.isnan(spd) else bool(spd <= lim),
        "vs_pd": None,
    }
    if pd is not None and m is not pd and not g["fell"] and not pd["ground"]["fell"]:
        out["vs_pd"] = bool(pitch_rmse(m) <= TARGETS["ratio"] * pitch_rmse(pd))
    return out


def _value(row: dict, target: str) -> str:
    """The measured quantity behind ``target`` in a sweep row, as text."""
    if target == "no_fall":
        return "no fall" if not row["fell"] else f"fell at {row['fall_time_s']:.2f} s"
    if target == "crutch_load":
        return f"{100 * row['crutch_load_mean_bw']:.1f} % / {100 * row['crutch_load_peak_bw']:.1f} %"
    if target == "cop_inside":
        v = row["cop_inside_share"]
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f} %"
    if target == "at_limit":
        return f"{100 * row['at_limit_share']:.2f} %"
    if target == "peak_speed":
        return f"{row['peak_speed_rad_s']:.2f} rad/s"
    r = row.get("pitch_vs_pd")
    return "-" if r is None or (isinstance(r, float) and math.isnan(r)) else f"{r:.2f} x PD"


def _score(row: dict, target: str) -> float:
    """Smaller is closer to the target (to name the best point when none meets it)."""
    if target == "no_fall":
        return -(row["fall_time_s"] if row["fell"] else math.inf)
    if target == "crutch_load":
        return max(row["crutch_load_mean_bw"] / TARGETS["crutch_mean"],
                   row["crutch_load_peak_bw"] / TARGETS["crutch_peak"])
    if target == "cop_inside":
        v = row["cop_inside_share"]
        return -(v if v is not None and not (isinstance(v, float) and math.isnan(v)) else -1.0)
    if target == "at_limit":
        return row["at_limit_share"]
    if target == "peak_speed":
        return row["peak_speed_rad_s"]
    r = row.get("pitch_vs_pd")
    return math.inf if r is None or (isinstance(r, float) and math.isnan(r)) else r


def _met(row: dict, target: str) -> bool | None:
    v = row.get("met_" + target)
    if v is None or (isinstance(v, float) and math.isnan(v)) or v == "":
        return None
    if isinstance(v, str):  # read back from a CSV as text
        return v == "True"
    return bool(v)


def _on_grid(row: dict) -> bool:
    return str(row.get("grid", True)) == "True"  # True, numpy's True or "True" read back from a CSV


def _num(row: dict, key: str) -> float:
    try:
        return float(row.get(key))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def point_text(row: dict, drive: bool = False, heel: bool = False) -> str:
    """``support 30 %, L_S 0.4 m`` (and ``, hip roll drive 92.6 N m`` with ``drive``,
    ``, heel lift 0.05 m`` with ``heel``)."""
    share, step = float(row[SHARE]), float(row[STEP])
    hr, hl = _num(row, HIP_ROLL), _num(row, HEEL)
    return (f"support {100 * share:.0f} %, L_S {step:g} m"
            + (f", hip roll drive {hr:.1f} N m" if drive and not math.isnan(hr) else "")
            + (f", heel lift {hl:g} m" if heel and not math.isnan(hl) else ""))


def _least(row: dict) -> tuple[float, float, float, float]:
    hr, hl = _num(row, HIP_ROLL), _num(row, HEEL)
    return (float(row[SHARE]), 0.0 if math.isnan(hr) else hr, 0.0 if math.isnan(hl) else hl,
            -float(row[STEP]))


def _varies(rows: list[dict], key: str) -> bool:
    return len({v for v in (_num(r, key) for r in rows) if not math.isnan(v)}) > 1


_WORST_MAX = ("crutch_load_mean_bw", "crutch_load_peak_bw", "at_limit_share", "peak_speed_rad_s", "pitch_vs_pd",
              "crutch_moment_rms_nm", "crutch_load_with_moment_mean_bw", "crutch_load_with_moment_peak_bw")


def merge_seeds(rows: list[dict]) -> list[dict]:
    """One row per (controller, point): where a sweep walked a point on several seeds of D_d,
    the worst seed's numbers (the largest crutch load, at-limit share, peak speed and ratio to
    PD, the smallest CoP inside share, a fall if any seed fell, at the earliest time) and a target
    met only where every seed met it (False if any seed missed it, else None if any was not
    judged); ``seeds`` says how many walks the row stands for. Rows of one walk pass through
    (their verdicts as True / False / None)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["point"]), []).append(r)
    out = []
    for group in groups.values():
        if len(group) == 1:  # the verdicts as True / False / None however they were read
            out.append({**group[0], "seeds": 1, **{"met_" + t: _met(group[0], t) for t in TARGET_NAMES}})
            continue
        m = dict(group[0], seeds=len(group))
        for key in _WORST_MAX:
            if key not in group[0]:
                continue
            vals = [_num(r, key) for r in group]
            m[key] = math.nan if any(math.isnan(v) for v in vals) else max(vals)
        cops = [_num(r, "cop_inside_share") for r in group]
        m["cop_inside_share"] = math.nan if any(math.isnan(v) for v in cops) else min(cops)
        fell = [r for r in group if str(r["fell"]) == "True"]
        m["fell"] = bool(fell)
        m["fall_time_s"] = min(float(r["fall_time_s"]) for r in fell) if fell else None
        for t in TARGET_NAMES:
            v = [_met(r, t) for r in group]
            m["met_" + t] = False if False in v else (None if None in v else True)
        out.append(m)
    return out


def what_it_takes(rows: list[dict], show: tuple[str, ...] = ()) -> list[dict]:
    """For each controller and target, the least point of a ground sweep that meets it.

    Rows of the same point and controller on several seeds count as one, the worst seed's
    (:func:`merge_seeds`). Least: the smallest constant crutch weight support share, then the
    weakest hip roll drive, then the least heel lift (each where the rows differ in it), then the
    longest stride (module docstring). Where no point meets a target, the closest point (a walk
    that lasted, if any).

    Parameters
    ----------
    rows : list of dict
        One per (point, controller), as ``ground_sweep.csv`` (:func:`exowalk.sweep.ground.run_ground_sweep`):
        the two swept paths (``SHARE``, ``STEP``), ``controller``, the measured columns and
        ``met_<target>`` (True, False or None / NaN for not judged); a row whose ``grid`` is False
        (an extra point of the sweep) is left out.
    show : tuple of str, default ()
        Optional axes (``HIP_ROLL``, ``HEEL``) to name in each point's text even where the rows do
        not differ in them (an axis the rows differ in is always named).

    Returns
    -------
    list of dict
        In the order of the controllers' first rows, then of ``TARGET_NAMES``: ``controller``,
        ``target``, ``met`` (True when some point meets it; None when no point was judged),
        ``point`` (its text, or the closest point's), ``value`` (what was measured there),
        ``points`` (how many points were judged), ``row`` (that row's own ``point`` label).
    """
    rows = merge_seeds([r for r in rows if _on_grid(r)])
    drive, heel = (HIP_ROLL in show or _varies(rows, HIP_ROLL)), (HEEL in show or _varies(rows, HEEL))
    out = []
    names = list(dict.fromkeys(r["controller"] for r in rows))
    for name in names:
        mine = [r for r in rows if r["controller"] == name]
        for target in TARGET_NAMES:
            judged = [r for r in mine if _met(r, target) is not None]
            if not judged:
                if target != "vs_pd" or name != "pd":
                    out.append({"controller": name, "target": target, "met": None, "point": "-",
                                "value": "not judged at any point", "points": 0})
                continue
            ok = [r for r in judged if _met(r, target)]
            if ok:
                best = min(ok, key=_least)
            else:
                # a walk that lasted beats one that fell (its numbers cover the whole walk)
                best = min(judged, key=lambda r: (bool(r["fell"]) and target != "no_fall", _score(r, target),
                                                  *_least(r)))
            out.append({"controller": name, "target": target, "met": bool(ok), "point": point_text(best, drive, heel),
                        "value": _value(best, target) + (f" (worst of {best['seeds']} seeds)"
                                                         if best["seeds"] > 1 else ""),
                        "points": len(judged),
                        "row": best.get("point")})
    return out


__all__ = ["HEEL", "HIP_ROLL", "PITCH", "TARGETS", "TARGET_NAMES", "TARGET_TEXT", "crutch_load_met", "judge",
           "merge_seeds", "peak_speed", "pitch_rmse", "what_it_takes"]
