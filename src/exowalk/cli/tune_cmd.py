"""``exowalk tune``: the model design of the ARC for the configured plant (docs/tuning.md).

Plans the gait, builds the controller's model (``control.nominal``: the built-in description
or ``plant.user_model``), derives every gain by the rules of ``control/design.py`` and prints
one row per joint with the stability condition of each rule. ``--out FILE.toml`` writes the
effective configuration with every derived gain as an explicit override of
``[control.arc.model]``, which ``--config`` accepts and which builds the same controller.
Exit status 0 when every condition holds, 3 when one does not (the table says which).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.errors import ExowalkError


def tune_table(bundle) -> tuple[list[str], list[list[str]], list[str]]:
    """Header, one row per joint, and the failed conditions (empty when all hold)."""
    from exowalk.joints import JOINTS

    d = bundle.design
    head = ["joint", "M_d [kg m^2]", "f_n [Hz]", "zeta", "K [N m s/rad]", "K Lambda [N m/rad]",
            "Gamma", "|phi| [N m]", "Q cut [Hz]", "lead [ms]", "learn margin", "f_o [Hz]", "K_d",
            "settle [s]", "Routh", "tau(e_b) [N m]", "noise [N m]", "RBF fit [N m]"]
    rows, failed = [], []
    for i, j in enumerate(JOINTS):
        rows.append([
            j, f"{d.m_min[i]:.3f}-{d.m_max[i]:.3f}", f"{d.omega_n[i] / (2 * math.pi):.2f}", f"{d.zeta:.2f}",
            f"{d.K[i]:.2f}", f"{d.K[i] * d.Lambda[i]:.1f}", f"{d.Gamma[i]:.1f}", f"{d.phi_bound[i]:.1f}",
            f"{d.q_cutoff_hz[i]:.2f}", f"{1e3 * d.lead_s[i]:.0f}", f"{d.learn_margin[i]:.3f}",
            f"{d.omega_o[i] / (2 * math.pi):.2f}", f"{d.K_d[i]:.3f}", f"{d.settle_s[i]:.2f}",
            f"{d.routh_margin[i]:.2f}",
            f"{d.torque_at_budget[i]:.1f}/{d.torque_limit[i]:.1f}", f"{d.noise_torque[i]:.3f}",
            f"{bundle.rbf_fit_rms[i]:.3f}",
        ])
        if not d.learn_margin[i] > 0:
            failed.append(f"{j}: the learning law does not converge over the inertia range (margin "
                          f"{d.learn_margin[i]:.3f})")
        if not d.routh_margin[i] > 1:
            failed.append(f"{j}: the observer is faster than the loop allows (Routh ratio {d.routh_margin[i]:.2f})")
        if not d.torque_at_budget[i] <= d.torque_limit[i]:
            failed.append(f"{j}: the stiffness needs {d.torque_at_budget[i]:.1f} N m at the error budget")
    return head, rows, failed


def tuned_config(cfg, bundle):
    """``cfg`` with the derived gains written as explicit overrides of ``control.arc.model``."""
    from exowalk.config import config_from_dict

    d = bundle.design
    data = cfg.model_dump(mode="json")
    m = data["control"]["arc"]["model"]
    data["control"]["arc"]["design"] = "model"
    for key, val in (("Lambda", d.Lambda), ("K", d.K), ("Gamma", d.Gamma), ("K_d", d.K_d),
                     ("phi_bound", d.phi_bound), ("q_cutoff_hz", d.q_cutoff_hz), ("lead_s", d.lead_s)):
        m[key] = [float(x) for x in np.asarray(val)]
    m["rbf_width"] = float(bundle.rbf_width)
    return config_from_dict(data)


@app.command()
def tune(
    config: ConfigOpt = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the tuned configuration (TOML) here.")] = None,
) -> None:
    """Derive the model design of the ARC for the configured plant and print it per joint."""
    from rich.console import Console
    from rich.table import Table

    from exowalk.config import config_to_toml
    from exowalk.control.model_build import model_design
    from exowalk.planning import plan_gait

    t0 = time.perf_counter()
    cfg = get_config(config)
    plan = plan_gait(cfg)
    bundle = model_design(cfg, plan.trajectory)
    head, rows, failed = tune_table(bundle)
    d = bundle.design
    console = Console(width=200)
    table = Table(title=f"ARC model design (gamma = {d.gamma:.3f} per cycle, velocity noise "
                        f"{d.velocity_noise:.2g} rad/s, model mass {bundle.total_mass:.1f} kg)")
    for h in head:
        table.add_column(h, justify="right")
    for r in rows:
        table.add_row(*r)
    console.print(table)
    print(f"RBF: {bundle.centres.shape[0]} centres, width {bundle.rbf_width:g} spacings, "
          f"Phi {np.round(bundle.Phi, 3).tolist()}")
    if out is not None:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text("# exowalk tune: the model design of the ARC, every derived gain as an override\n"
                           + config_to_toml(tuned_config(cfg, bundle)))
        except OSError as err:
            raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
        print(f"wrote {out}")
    print(f"tuned in {time.perf_counter() - t0:.2f} s")
    if failed:
        for f in failed:
            print(f"exowalk tune: {f}", file=sys.stderr)
        raise typer.Exit(3)
