"""The walking plan as files, figures and lines: what ``exowalk plan`` makes (Section II).

:func:`make_plan` plans the gait (``planning.plan_gait``: footsteps, DCM, COM, swing ankles,
IK, drive limits); :func:`write_plan_files` writes ``trajectory.csv``, ``plan.csv`` and
``plan.json`` (``planning.io.write_plan``) and, with ``zmp_check`` (the built-in model only),
``plan_mbzmp.csv``: the ZMP of the plan on the full exoskeleton + wearer model sampled every
``zmp_every`` seconds (``model.multibody``), with both ZMP margins in the support polygon
(``analysis.support.zmp_margins``); with ``figures`` the PNGs of Figs. 5-6, the ankles, the
joints and the ZMP check, drawn from the arrays in memory. :func:`plan_lines` are the lines
the command prints: the period, the steps, the joint ranges, the gait's shape checks, the
drive limits' notes and warnings, the multibody ZMP margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from exowalk.errors import ExowalkError


def check_zmp_every(zmp_every: float) -> float:
    """``--zmp-every``: a positive, finite time step [s]."""
    if not (0.0 < zmp_every < float("inf")):
        raise ExowalkError("--zmp-every", f"must be a positive time step [s], got {zmp_every}")
    return zmp_every


def make_plan(cfg):
    """``plan_gait(cfg)`` (an unplannable step is an ExowalkError naming the field)."""
    from exowalk.planning import plan_gait

    return plan_gait(cfg)


@dataclass
class PlanFiles:
    """What :func:`write_plan_files` wrote.

    Attributes
    ----------
    names : list of str
        The files, relative to the folder.
    margins : dict or None
        ``zmp_margins`` of the check (None without it).
    notes : list of str
        Lines to say (the check skipped for a user's model).
    """

    names: list = field(default_factory=list)
    margins: dict | None = None
    notes: list = field(default_factory=list)


def write_plan_files(cfg, plan, folder: Path, zmp_check: bool = True, zmp_every: float = 0.01,
                     figures: bool = False) -> PlanFiles:
    """Write the plan's files (and figures) into ``folder`` (the module docstring)."""
    from exowalk.planning import write_plan

    d = Path(folder)
    write_plan(plan, d)
    res = PlanFiles(["trajectory.csv", "plan.csv", "plan.json"])
    if zmp_check and cfg.plant.user_model is not None:
        res.notes.append("multibody ZMP check skipped: it uses the built-in exoskeleton + wearer model, "
                         "not plant.user_model")
        zmp_check = False
    mb = None
    if zmp_check:
        from exowalk.analysis.support import zmp_margins
        from exowalk.model.multibody import MBZMP_COLUMNS, write_plan_mbzmp

        out = write_plan_mbzmp(cfg, plan, d, every=zmp_every)
        res.names.append("plan_mbzmp.csv")
        mb = {c: out[c] for c in MBZMP_COLUMNS if c in out}  # the file's columns, in memory
        res.margins = zmp_margins(plan.signals, mb, plan.meta)
    if figures:
        from exowalk.analysis.figures_plan import plan_sections
        from exowalk.planning.io import trajectory_columns

        traj = dict(zip(*trajectory_columns(plan)))
        for s in plan_sections(d, plan.signals, traj, plan.meta):
            res.names += [f.path for f in s.figures]
        if zmp_check:
            from exowalk.analysis.figures_zmp import zmp_sections

            for s in zmp_sections(d, plan.signals, mb, plan.meta, res.margins):
                res.names += [f.path for f in s.figures]
    return res


def plan_lines(plan, margins: dict | None) -> tuple[list[str], list[str]]:
    """(lines for stdout, warnings for stderr) of a plan (the module docstring)."""
    from exowalk.planning.shape import summary_lines

    m = plan.meta
    out = [f"planned {m['duration_s']:g} s: period {m['period_s']:g} s from {m['periodic_start_s']:g} s, "
           f"{len(m['footsteps'])} steps, pelvis at {m['geometry']['pelvis_height']:.3f} m"]
    rng = ", ".join(f"{j} [{r['min_deg']:.1f}, {r['max_deg']:.1f}]" for j, r in m["joint_ranges"].items())
    out.append(f"joint ranges (deg): {rng}")
    out += list(summary_lines(m))
    lim = m["drive_limits"]
    err = [note["text"] for note in lim["retimed"]]
    err += [f"warning: {v} (gait.enforce_drive_limits = false keeps the literal plan)"
            for v in lim["speed_violations"]]
    err += [f"warning: multibody inverse dynamics on the ground: {v}" for v in lim["torque_violations"]]
    if m.get("multibody_zmp") is not None:
        z = m["multibody_zmp"]
        out.append(f"multibody ZMP {'corrected' if z['corrected'] else 'not corrected'}: smallest margin "
                   f"{m['multibody_zmp_margin_mm']:.1f} mm at t = {z['margin_t_s']:.2f} s (single support "
                   f"{z['margin_single_support_mm']:.1f} mm; uncorrected {z['margin_uncorrected_mm']:.1f} mm)")
    if margins is not None:
        z = margins
        out.append(
            f"ZMP margin in the support polygon: LIPM {1e3 * z['lipm_margin_m']:.1f} mm, multibody "
            f"{1e3 * z['mb_margin_m']:.1f} mm at t = {z['mb_margin_t_s']:.2f} s (outside for "
            f"{z['mb_outside_s']:.3f} s; repeated cycles {1e3 * z['mb_margin_periodic_m']:.1f} mm); "
            f"max |ZMP_mb - ZMP_LIPM| {1e3 * z['max_distance_m']:.1f} mm")
    return out, err
