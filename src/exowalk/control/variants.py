"""The named ARC variants that ``--controller NAME`` selects (registered by ``registry``).

=================  ==========================  ========  =====
name               repetitive law              observer  RBF
=================  ==========================  ========  =====
``arc``            fully saturated (49)        yes       yes
``arc-partial``    partially saturated (35)    yes       yes
``arc-noobserver`` fully saturated (49)        no        yes
``rbf``            none (tau1 of (48) only)    no        yes
``arc-rlc``        fully saturated (49)        no        no
``arc-phase``      fully saturated (49)        yes       yes
``arc-rlc-phase``  fully saturated (49)        no        no
=================  ==========================  ========  =====

``arc-rlc`` (tau = -alpha^-1 kappa z - phi_hat^T s) is not one of the paper's designs: it is the
ablation that isolates the repetitive learning from the RBF network and the observer.
The ``-phase`` variants index the repetitive memory by the reference's gait phase instead of
the time since the periodic start (beyond the paper; ``control.arc.memory = "phase"`` does
the same for any variant), so the learning survives a change of walking speed.

Every variant reads its gains from ``control.arc``; the period T and the start of the
periodic cycle come from the planned trajectory, the RBF centres are placed on its cycle,
and the torque limit is ``control.arc.torque_limit`` or else the plant's drive limit.
"""

from __future__ import annotations

import numpy as np

VARIANTS: dict[str, dict] = {
    "arc": {"law": "full", "observer": True, "rbf": True},
    "arc-partial": {"law": "partial", "observer": True, "rbf": True},
    "arc-noobserver": {"law": "full", "observer": False, "rbf": True},
    "rbf": {"law": "none", "observer": False, "rbf": True},
    "arc-rlc": {"law": "full", "observer": False, "rbf": False},
    "arc-phase": {"law": "full", "observer": True, "rbf": True, "memory": "phase"},
    "arc-rlc-phase": {"law": "full", "observer": False, "rbf": False, "memory": "phase"},
}


def plant_torque_limit(cfg) -> np.ndarray | None:
    """The drive's |tau| limit per joint from the plant config (``plant.drive``), if any:
    its ``torque_limit``, else peak_current * torque_constant * ratio * efficiency
    (the rule of ``config.plant.DriveConfig``). Read from the config only: no plant import."""
    drive = getattr(getattr(cfg, "plant", None), "drive", None)
    if drive is None:
        return None
    if getattr(drive, "torque_limit", None) is not None:
        return np.asarray(drive.torque_limit, dtype=np.float64)
    try:
        lim = drive.peak_current * drive.torque_constant * drive.ratio * drive.efficiency
    except AttributeError:
        return None
    return np.full(6, float(lim))


def make_arc_variant(name: str, cfg, trajectory, design: str | None = None):
    """Build the variant ``name`` for the config ``cfg`` and the planned ``trajectory``.

    ``design`` (default ``cfg.control.arc.design``): ``"paper"``, the paper's gains literally
    (``control/arc.py``); ``"model"``, the gains derived from the controller's model
    (``control/arc_model.py``, ``control/model_build.py``, docs/tuning.md)."""
    arc = cfg.control.arc
    design = arc.design if design is None else design
    if design == "model":
        from exowalk.control.model_build import make_model_arc

        return make_model_arc(cfg, trajectory, name=name, **VARIANTS[name])
    from exowalk.control.arc import ARCController
    from exowalk.control.rbf import centres_on_cycle

    lim = arc.torque_limit if arc.torque_limit is not None else plant_torque_limit(cfg)
    if arc.torque_limit is None and lim is not None:
        lim = lim / cfg.control.output_scale  # the drive's limit in controller units
    return ARCController(
        arc,
        dt=1.0 / cfg.control.rate_hz,
        period=trajectory.period,
        t_learn=trajectory.periodic_start,
        centres=centres_on_cycle(trajectory, arc.nodes),
        torque_limit=lim,
        name=name,
        **VARIANTS[name],
    )
