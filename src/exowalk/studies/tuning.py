"""The model design of the ARC for the configured plant, as a table (``exowalk tune``, docs/tuning.md).

:func:`design` plans the gait and builds the controller's model (``control.nominal``: the
built-in description or ``plant.user_model``) and derives every gain by the rules of
``control/design.py`` (:func:`exowalk.control.model_build.model_design`). :func:`tune_table`
gives one row per joint: the inertia range M_d [kg m^2], the loop's natural frequency f_n =
omega_n / 2 pi [Hz] and damping zeta, K [N m s/rad], the stiffness K Lambda [N m/rad], Gamma,
the bound |phi|, the Q filter's cut and lead, the learning margin, the observer's f_o and
K_d, the settling time, the Routh ratio, the torque at the error budget against the limit, the
noise torque and the RBF fit; and the conditions that fail (the learning law converges over
the inertia range: margin > 0; the observer is slower than the loop allows: Routh ratio > 1;
the stiffness's torque at the error budget is within the limit). :func:`tuned_config` writes
every derived gain as an explicit override of ``[control.arc.model]``, which builds the same
controller.
"""

from __future__ import annotations

import math

import numpy as np


def design(cfg):
    """The ``DesignBundle`` of ``cfg``'s model design (plans the gait first)."""
    from exowalk.control.model_build import model_design
    from exowalk.planning import plan_gait

    return model_design(cfg, plan_gait(cfg).trajectory)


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


def title(bundle) -> str:
    """The table's title: gamma per cycle, the velocity noise, the model's mass."""
    d = bundle.design
    return (f"ARC model design (gamma = {d.gamma:.3f} per cycle, velocity noise "
            f"{d.velocity_noise:.2g} rad/s, model mass {bundle.total_mass:.1f} kg)")


def rbf_line(bundle) -> str:
    """The RBF network: centres, width, the fitted weights."""
    return (f"RBF: {bundle.centres.shape[0]} centres, width {bundle.rbf_width:g} spacings, "
            f"Phi {np.round(bundle.Phi, 3).tolist()}")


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


def tuned_toml(cfg, bundle) -> str:
    """The TOML ``exowalk tune --out`` writes: the effective configuration, every derived gain an override."""
    from exowalk.config import config_to_toml

    return ("# exowalk tune: the model design of the ARC, every derived gain as an override\n"
            + config_to_toml(tuned_config(cfg, bundle)))
