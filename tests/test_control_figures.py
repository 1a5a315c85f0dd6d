"""Figs. 11-14 from a log.csv, and the Fig. 16 claims table (analysis reads files only)."""

import numpy as np
import pandas as pd

from exowalk.analysis.figures_compare import claims_table, verdict
from exowalk.analysis.figures_learning import learning_sections
from exowalk.joints import JOINTS


def _log(tmp_path, with_phi=True):
    t = np.arange(0, 12, 0.01)
    cols = {"t": t}
    for i, j in enumerate(JOINTS):
        cols[f"q_{j}"] = np.sin(t + i)
        if with_phi:
            cols[f"phi_{j}"] = np.clip(np.sin(0.3 * t + i) * 2, -1, 1)
            cols[f"tau2_{j}"] = -cols[f"phi_{j}"] * t / (1 + t)
            cols[f"qhat2_{j}"] = 0.1 * t
            cols[f"beta_norm_{j}"] = np.sqrt(t)
    pd.DataFrame(cols).to_csv(tmp_path / "log.csv", index=False)


def test_learning_sections_write_figs_11_to_14(tmp_path):
    _log(tmp_path)
    secs = learning_sections(tmp_path, "arc")
    paths = [f.path for f in secs[0].figures]
    assert paths == ["fig11_arc.png", "fig12_arc.png", "fig13_arc.png", "fig14_arc.png", "observer_rbf_arc.png"]
    for p in paths:
        assert (tmp_path / p).stat().st_size > 1000
    assert all(f.caption for f in secs[0].figures)
    assert "phi_hat_6 (lhr)" in secs[0].figures[2].caption  # Fig. 13: phi_1, phi_2, phi_6


def test_learning_sections_skip_a_pd_log(tmp_path):
    _log(tmp_path, with_phi=False)
    assert learning_sections(tmp_path, "pd") == []


def test_claims_table_verdicts():
    rows = []
    for j, (a, p) in zip(JOINTS, [(1.0, 1.0), (0.5, 1.0), (1.0, 1.02), (2.0, 1.0), (0.1, 1.0), (0.8, 1.0)]):
        rows += [{"joint": j, "controller": "arc", "mae_deg": a, "rmse_deg": a},
                 {"joint": j, "controller": "pd", "mae_deg": p, "rmse_deg": p}]
    t = claims_table(pd.DataFrame(rows))
    got = {r[0]: (r[-2], r[-1]) for r in t.rows}
    assert got["LHP"] == ("similar", "agrees") and got["LKP"] == ("better", "agrees")
    assert got["RHP"] == ("similar", "agrees") and got["RKP"] == ("worse", "DISAGREES")
    assert verdict(float("nan")) == "n/a"
