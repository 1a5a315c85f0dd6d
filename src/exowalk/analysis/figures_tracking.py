"""The paper's Figs. 7-10 for one run, drawn from its ``log.csv`` and ``metrics.json``.

Figs. 7-9: desired vs actual angle and the tracking error e = q - q_d per joint pair
(7: left hip pitch, left knee pitch; 8: right hip pitch, right knee pitch; 9: right hip roll,
left hip roll), in degrees. Fig. 10: the applied torque, (a) hip pitch, (b) knee pitch,
(c) hip roll, left and right together. Reads files only (analysis imports no simulator).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from exowalk.analysis.report import Figure, Section, Table
from exowalk.io.tables import read_log
from exowalk.joints import JOINT_LONG_NAMES, JOINTS

FIG_PAIRS = {
    7: ("lhp", "lkp"),
    8: ("rhp", "rkp"),
    9: ("rhr", "lhr"),
}
TORQUE_PAIRS = (("hip pitch", "lhp", "rhp"), ("knee pitch", "lkp", "rkp"), ("hip roll", "lhr", "rhr"))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def tracking_figure(df: pd.DataFrame, joints: tuple[str, str], path: Path, title: str) -> None:
    plt = _plt()
    t = df["t"].to_numpy()
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for col, j in enumerate(joints):
        q = np.rad2deg(df[f"q_{j}"].to_numpy())
        qd = np.rad2deg(df[f"qd_{j}"].to_numpy())
        ax = axes[0, col]
        ax.plot(t, qd, "r-", lw=1.2, label="desired")
        ax.plot(t, q, "b-", lw=0.9, label="actual")
        ax.set_ylabel("angle [deg]")
        ax.set_title(f"({'ab'[col]}) {JOINT_LONG_NAMES[j]}")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
        ax = axes[1, col]
        ax.plot(t, q - qd, "k-", lw=0.8)
        ax.set_ylabel("error [deg]")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    # fixed margins: tight_layout was 40% of the figure's time
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.09, top=0.9, wspace=0.2, hspace=0.1)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def torque_figure(df: pd.DataFrame, path: Path, title: str, limits: dict | None = None) -> None:
    plt = _plt()
    t = df["t"].to_numpy()
    fig, axes = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True)
    for ax, (label, jl, jr), letter in zip(axes, TORQUE_PAIRS, "abc"):
        ax.plot(t, df[f"tau_{jl}"], "b-", lw=0.8, label=f"left {label}")
        ax.plot(t, df[f"tau_{jr}"], "r-", lw=0.8, label=f"right {label}")
        if limits:
            lim = limits.get(jl)
            if lim:
                ax.axhline(lim, color="gray", ls="--", lw=0.7)
                ax.axhline(-lim, color="gray", ls="--", lw=0.7)
        ax.set_ylabel("torque [N m]")
        ax.set_title(f"({letter}) {label}")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.07, top=0.92, hspace=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tracking_sections(out_dir: str | Path, label: str | None = None,
                      report_dir: str | Path | None = None) -> list[Section]:
    """Write fig7-fig10 PNGs of the run in ``out_dir`` and return their report sections.

    ``out_dir`` holds ``log.csv`` and ``metrics.json`` of ``exowalk simulate``; the PNGs
    (``fig7_<label>.png`` ...) go beside them. Figure paths in the sections are relative to
    ``report_dir`` (the folder of ``report.html``; default ``out_dir``).
    """
    import os

    out = Path(out_dir)
    rel = Path(report_dir) if report_dir is not None else out
    df = read_log(out, ["t"] + [f"{p}_{j}" for p in ("q", "qd", "tau") for j in JOINTS])
    metrics = json.loads((out / "metrics.json").read_text())
    name = label or metrics.get("controller", "run")
    limits = metrics.get("torque_limit_nm")
    figs = []
    for num, pair in FIG_PAIRS.items():
        fname = f"fig{num}_{name}.png"
        a, b = (JOINT_LONG_NAMES[j] for j in pair)
        tracking_figure(df, pair, out / fname, f"Fig. {num} ({name}): {a} and {b}")
        figs.append(Figure(os.path.relpath(out / fname, rel),
                           f"Fig. {num} ({name}): desired (red) and actual (blue) angle and "
                           f"tracking error of {a} and {b}, in degrees."))
    fname = f"fig10_{name}.png"
    torque_figure(df, out / fname, f"Fig. 10 ({name}): control input", limits)
    figs.append(Figure(os.path.relpath(out / fname, rel), f"Fig. 10 ({name}): applied torque per joint, left and right "
                              "(dashed: drive torque limit)."))
    rows = []
    for j in JOINTS:
        m = metrics["joints"].get(j, {})
        rows.append([j, m.get("mae_deg", float("nan")), m.get("rmse_deg", float("nan")),
                     m.get("max_abs_deg", float("nan")), m.get("saturated_ticks", 0)])
    table = Table(f"Tracking of the {name} run ({metrics.get('duration_s', 0):.1f} s, seed {metrics.get('seed')})",
                  ["joint", "MAE [deg]", "RMSE [deg]", "max |e| [deg]", "saturated ticks"], rows)
    text = [
        f"Controller {name!r} on the simulated suspended exoskeleton (pelvis fixed, legs swinging "
        f"through the planned gait), controller at {metrics.get('rate_hz', 1000):g} Hz, MuJoCo "
        f"{metrics.get('integrator', '')} at {metrics.get('timestep_s', 0) * 1e3:g} ms, "
        f"drive: {metrics.get('motor', '')}."
    ]
    return [Section(title=f"Tracking, {name} (Figs. 7-10)", text=text, figures=figs, tables=[table])]
