"""The comparison of controllers (the paper's Fig. 16) and the per-cycle learning curves,
drawn from the csv files ``exowalk compare`` writes (files only, no control or sim import).

``comparison.csv``: ``joint, controller, mae_deg, rmse_deg`` over the whole run.
``comparison_cycles.csv``: ``controller, cycle, t_start, joint, rmse_deg`` per whole gait
cycle of the periodic part (does the learning converge?).

The paper's claim (Section IV-B, Fig. 16): ARC and PD are similar on LHP and RHP, and ARC is
better on the other joints. ``claims_table`` sets it beside a run: per joint the ARC/PD
ratio of RMSE and a verdict (better: ratio < 0.9, similar: 0.9-1.1, worse: > 1.1).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from exowalk.analysis.report import Figure, Section, Table
from exowalk.joints import JOINTS

PAPER_CLAIM = {"lhp": "similar", "rhp": "similar", "lkp": "better", "rkp": "better",
               "rhr": "better", "lhr": "better"}
COLORS = {"pd": "tab:gray", "pd-matched": "tab:olive", "pd-ff": "tab:cyan", "arc-paper": "tab:brown",
          "arc": "tab:red", "arc-partial": "tab:orange",
          "arc-noobserver": "tab:blue", "rbf": "tab:green", "arc-rlc": "tab:purple"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def verdict(ratio: float) -> str:
    if not np.isfinite(ratio):
        return "n/a"
    return "better" if ratio < 0.9 else ("similar" if ratio <= 1.1 else "worse")


def comparison_figure(csv: str | Path, png: str | Path) -> None:
    """Fig. 16: MAE and RMSE per joint, one bar per controller (degrees, log scale if wide)."""
    plt = _plt()
    df = pd.read_csv(csv)
    ctrls = list(dict.fromkeys(df["controller"]))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    x = np.arange(len(JOINTS))
    width = 0.8 / max(len(ctrls), 1)
    for ax, col, lab in ((axes[0], "mae_deg", "MAE [deg]"), (axes[1], "rmse_deg", "RMSE [deg]")):
        vals_all = []
        for i, c in enumerate(ctrls):
            sub = df[df["controller"] == c].set_index("joint")
            vals = np.array([sub[col].get(j, np.nan) for j in JOINTS], dtype=float)
            vals_all.append(vals)
            ax.bar(x + (i - (len(ctrls) - 1) / 2) * width, vals, width, label=c, color=COLORS.get(c))
        v = np.concatenate(vals_all) if vals_all else np.array([1.0])
        v = v[np.isfinite(v) & (v > 0)]
        if v.size and v.max() / v.min() > 30:
            ax.set_yscale("log")
        ax.set_xticks(x, [j.upper() for j in JOINTS])
        ax.set_ylabel(lab)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 16: tracking error per joint, each controller on the same plant, disturbances and seed",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def cycles_figure(csv: str | Path, png: str | Path) -> None:
    """RMSE per gait cycle and joint, one line per controller."""
    plt = _plt()
    df = pd.read_csv(csv)
    ctrls = list(dict.fromkeys(df["controller"]))
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for ax, j in zip(axes.ravel(), JOINTS):
        sub = df[df["joint"] == j]
        for c in ctrls:
            s = sub[sub["controller"] == c].sort_values("cycle")
            ax.plot(s["cycle"] + 1, s["rmse_deg"], "o-", ms=3, lw=1, label=c, color=COLORS.get(c))
        ax.set_title(j.upper(), fontsize=9)
        ax.set_ylabel("RMSE [deg]")
        ax.grid(alpha=0.3)
        vals = pd.to_numeric(sub["rmse_deg"], errors="coerce").to_numpy(dtype=float)
        vals = vals[np.isfinite(vals) & (vals > 0)]
        if vals.size and vals.max() / vals.min() > 30:
            ax.set_yscale("log")
    for ax in axes[-1]:
        ax.set_xlabel("gait cycle")
    if axes[0, 0].get_legend_handles_labels()[0]:
        axes[0, 0].legend(fontsize=7)
    fig.suptitle("RMSE per gait cycle of the periodic part (does the learning converge?)", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def claims_table(df: pd.DataFrame, arc: str = "arc", base: str = "pd") -> Table:
    rows = []
    for j in JOINTS:
        a = df[(df["controller"] == arc) & (df["joint"] == j)]
        b = df[(df["controller"] == base) & (df["joint"] == j)]
        if a.empty or b.empty:
            continue
        ra, rb = float(a["rmse_deg"].iloc[0]), float(b["rmse_deg"].iloc[0])
        ma, mb = float(a["mae_deg"].iloc[0]), float(b["mae_deg"].iloc[0])
        ratio = ra / rb if rb > 0 else float("nan")
        v = verdict(ratio)
        rows.append([j.upper(), PAPER_CLAIM[j], ma, mb, ra, rb, ratio, v,
                     "agrees" if v == PAPER_CLAIM[j] else "DISAGREES"])
    return Table(f"The paper's claim (Fig. 16) beside this run: {arc} vs {base}",
                 ["joint", "paper", f"MAE {arc} [deg]", f"MAE {base} [deg]", f"RMSE {arc} [deg]",
                  f"RMSE {base} [deg]", "RMSE ratio", "this run", "vs paper"], rows)


def compare_sections(out_dir: str | Path, report_dir: str | Path | None = None) -> list[Section]:
    """Write comparison.png and comparison_cycles.png from the csvs in ``out_dir`` and return
    the report section (figure paths relative to ``report_dir``, default ``out_dir``)."""
    out = Path(out_dir)
    rel = Path(report_dir) if report_dir is not None else out
    df = pd.read_csv(out / "comparison.csv")
    comparison_figure(out / "comparison.csv", out / "comparison.png")
    figs = [Figure(os.path.relpath(out / "comparison.png", rel),
                   "Fig. 16: MAE and RMSE per joint of every controller, run on the same plant, "
                   "disturbances, seed and reference (degrees).")]
    if (out / "comparison_cycles.csv").exists():
        cycles_figure(out / "comparison_cycles.csv", out / "comparison_cycles.png")
        figs.append(Figure(os.path.relpath(out / "comparison_cycles.png", rel),
                           "RMSE per gait cycle of the periodic part, per joint and controller: a learning "
                           "controller's curve should fall over the cycles."))
    tables = [claims_table(df)]
    wide = df.pivot(index="joint", columns="controller", values="rmse_deg").reindex(list(JOINTS))
    tables.append(Table("RMSE [deg] per joint and controller", ["joint", *wide.columns],
                        [[j.upper(), *wide.loc[j].tolist()] for j in JOINTS]))
    t = tables[0]
    dis = [r[0] for r in t.rows if r[-1] == "DISAGREES"]
    text = [("This run agrees with the paper's Fig. 16 on every joint." if not dis else
             f"This run disagrees with the paper's Fig. 16 on {', '.join(dis)}: see the table; the plant "
             "was not tuned to agree.")]
    return [Section(title="Comparison with PD (Fig. 16) and learning per cycle", text=text, figures=figs,
                    tables=tables)]
