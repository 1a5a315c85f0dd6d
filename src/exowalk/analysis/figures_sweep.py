"""The sweep figure, from ``sweep.csv`` only: RMSE against the first swept parameter.

One panel per joint and one for the mean over the joints; one line per controller. Where
other parameters (or seeds) were swept too, each line is their mean and the band their
min..max. Numeric values are placed on a numeric axis (logarithmic when positive and spanning
more than a decade); other values (lists, names) one per tick, in the order of the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from exowalk.joints import JOINTS


def _numeric(values: list[str]) -> np.ndarray | None:
    try:
        x = np.array([float(v) for v in values])
    except ValueError:
        return None
    return x if np.all(np.isfinite(x)) else None


def sweep_figure(csv_path: str | Path, png_path: str | Path) -> Path | None:
    """Draw ``png_path`` from ``csv_path``; None if the csv holds no finished job."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import pandas as pd
    from matplotlib.ticker import NullFormatter

    df = pd.read_csv(csv_path, dtype=str, keep_default_na=False)
    cols = list(df.columns)
    params = cols[cols.index("job") + 1:cols.index("controller")]  # the swept paths (file contract)
    df = df[df["status"] == "ok"].copy()
    if df.empty:
        return None
    df["rmse_deg"] = df["rmse_deg"].astype(float)
    xname = params[0] if params else None
    xs_tok = list(dict.fromkeys(df[xname])) if xname else [""]
    xnum = _numeric(xs_tok)
    order = np.argsort(xnum) if xnum is not None else np.arange(len(xs_tok))
    xs_tok = [xs_tok[i] for i in order]
    xpos = xnum[order] if xnum is not None else np.arange(len(xs_tok), dtype=float)
    panels = [j for j in (*JOINTS, "mean") if (df["joint"] == j).any()]
    ncol = 4 if len(panels) > 4 else len(panels)
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axs = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 2.8 * nrow), squeeze=False, sharex=True)
    logx = xnum is not None and np.all(xnum > 0) and xnum.max() / xnum.min() > 10
    for ax, j in zip(axs.flat, panels):
        dj = df[df["joint"] == j]
        for c in dict.fromkeys(df["controller"]):
            dc = dj[dj["controller"] == c]
            g = dc.groupby(xname)["rmse_deg"] if xname else dc.assign(_x="").groupby("_x")["rmse_deg"]
            mean, lo, hi = g.mean(), g.min(), g.max()
            y = np.array([mean.get(t, np.nan) for t in xs_tok])
            line, = ax.plot(xpos, y, "o-", label=c, ms=4)
            if (hi - lo).max() > 0:
                ax.fill_between(xpos, [lo.get(t, np.nan) for t in xs_tok], [hi.get(t, np.nan) for t in xs_tok],
                                color=line.get_color(), alpha=0.15, lw=0)
        ax.set_title("mean over joints" if j == "mean" else j, fontsize=9)
        ax.grid(alpha=0.3)
        if logx:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        if xnum is None:
            ax.set_xticks(xpos, xs_tok, rotation=30, fontsize=7)
        elif len(xs_tok) <= 12:  # the swept values themselves as the ticks
            ax.set_xticks(xpos, xs_tok, fontsize=8)
    for k, ax in enumerate(axs.flat):
        if k >= len(panels):
            ax.set_visible(False)
        elif k + ncol >= len(panels):  # nothing drawn below: label its x axis
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel(xname or "")
    for ax in axs[:, 0]:
        ax.set_ylabel("RMSE [deg]")
    others = [p for p in params[1:]]
    title = f"RMSE vs {xname}" + (f" (mean, band min..max over {', '.join(others)})" if others else "")
    fig.suptitle(title, fontsize=10)
    axs.flat[0].legend(fontsize=7)
    fig.tight_layout()
    png_path = Path(png_path)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path
