"""exowalk: DCM walking planning and adaptive repetitive control for walking exoskeletons.

Data flows one way (see docs/architecture.md):
``config -> planning -> reference -> (controller <-> plant) -> log -> analysis -> report``;
the studies (:mod:`exowalk.studies`: the comparison, the model study, the floor, the whole
reproduction) are built from those steps, and the ``exowalk`` command calls them.

The Python API is the names of ``__all__``, one per step of that flow::

    import exowalk

    cfg = exowalk.load_config()                      # the paper's parameters (or a TOML file)
    plan = exowalk.plan_gait(cfg)                    # Section II, eqs. 1-13
    ctrl = exowalk.make_controller("arc", cfg, plan.trajectory)   # eqs. 26-56 (or "pd")
    log = exowalk.simulate(cfg, ctrl, plan.trajectory, duration=10.0)   # the plant of eq. 14
    m = exowalk.log_metrics(log)                     # MAE / RMSE per joint (Fig. 16)
    exowalk.write_log(log, "out/arc")                # log.csv + metrics.json
    exowalk.run_comparison(cfg, "out/cmp", ("pd", "arc"))   # a study: several controllers, one plant
    rows = exowalk.run_ground_sweep(cfg, "out/takes", shares=(0.0, 0.6), steps=(0.4,))  # on the ground
    exowalk.what_it_takes(rows)                      # per target: the least crutch support that meets it

Importing ``exowalk`` is cheap: the names are resolved on first use (a module
``__getattr__``), so MuJoCo, Pinocchio, numba and pandas load only when a function that needs
them is called. Joints are always in the order of :data:`JOINTS`; angles are radians, torques
N m, times seconds.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS as _JOINTS

__version__ = "0.1.0"
"""The version of exowalk (PEP 440)."""

JOINTS: tuple[str, ...] = _JOINTS
"""The six controlled joints in the paper's order (Section IV-A): ``("lhp", "lkp", "rhp", "rkp",
"rhr", "lhr")`` = left hip pitch, left knee pitch, right hip pitch, right knee pitch, right hip
roll, left hip roll. Every per-joint array and list follows this order; files name joints in
their columns (``q_lhp``). Signs: pitch + = flexion, roll + = abduction."""

N_JOINTS: int = len(_JOINTS)
"""The number of controlled joints, 6."""

# name -> (module, attribute) of everything resolved lazily
_LAZY: dict[str, tuple[str, str]] = {
    # configuration
    "ExowalkConfig": ("exowalk.config", "ExowalkConfig"),
    "load_config": ("exowalk.config", "load_config"),
    "config_from_dict": ("exowalk.config", "config_from_dict"),
    "config_to_toml": ("exowalk.config", "config_to_toml"),
    # planning (Section II)
    "plan_gait": ("exowalk.planning.gait", "plan_gait"),
    "GaitPlan": ("exowalk.planning.gait", "GaitPlan"),
    "JointTrajectory": ("exowalk.reference", "JointTrajectory"),
    "Reference": ("exowalk.reference", "Reference"),
    # controllers (Section III)
    "make_controller": ("exowalk.control.registry", "make_controller"),
    # plant (eq. 14)
    "describe": ("exowalk.model.description", "describe"),
    "plant_model": ("exowalk.model", "plant_model"),
    "PlantModel": ("exowalk.model", "PlantModel"),
    "MujocoPlant": ("exowalk.sim.plant", "MujocoPlant"),
    "to_mjcf": ("exowalk.model.mjcf", "to_mjcf"),
    "to_urdf": ("exowalk.model.urdf", "to_urdf"),
    # simulation, comparison, metrics (Section IV)
    "simulate": ("exowalk.sim.loop", "simulate"),
    "SimLog": ("exowalk.sim.loop", "SimLog"),
    "log_metrics": ("exowalk.analysis.metrics", "of_log"),
    "tracking_metrics": ("exowalk.analysis.metrics", "tracking_metrics"),
    "mae_deg": ("exowalk.analysis.metrics", "mae_deg"),
    "rmse_deg": ("exowalk.analysis.metrics", "rmse_deg"),
    # studies (exowalk.studies): what the commands run
    "run_comparison": ("exowalk.studies.comparison", "run_comparison"),
    "run_model_study": ("exowalk.studies.model_study", "run_model_study"),
    "walk_on_ground": ("exowalk.studies.ground_walk", "walk_on_ground"),
    "run_floor": ("exowalk.studies.floor", "run_floor"),
    "reproduce": ("exowalk.studies.reproduce", "reproduce"),
    # the walk on the ground: what it takes (issue 9)
    "run_ground_sweep": ("exowalk.sweep.ground", "run_ground_sweep"),
    "what_it_takes": ("exowalk.analysis.ground_targets", "what_it_takes"),
    # files
    "write_plan": ("exowalk.planning.io", "write_plan"),
    "write_log": ("exowalk.studies.simulation", "write_walk"),
}


def controller_names() -> list[str]:
    """The names :func:`make_controller` accepts, as ``--controller`` does.

    Returns
    -------
    list of str
        ``"pd"`` (the baseline of Section IV-B) and the adaptive repetitive variants
        (``"arc"``: eq. 56 with the fully saturated learning law (49), the RBF network (50)
        and the disturbance observer (51-55); ``"arc-partial"``: eq. 35 instead of 49;
        ``"arc-noobserver"``, ``"rbf"``, ``"arc-rlc"``, ...; see ``exowalk simulate --help``).
    """
    from exowalk.control.registry import names

    return names()


__all__ = [
    "ExowalkConfig",
    "ExowalkError",
    "GaitPlan",
    "JOINTS",
    "JointTrajectory",
    "MujocoPlant",
    "N_JOINTS",
    "PlantModel",
    "Reference",
    "SimLog",
    "__version__",
    "config_from_dict",
    "config_to_toml",
    "controller_names",
    "describe",
    "load_config",
    "log_metrics",
    "mae_deg",
    "make_controller",
    "plan_gait",
    "plant_model",
    "reproduce",
    "rmse_deg",
    "run_comparison",
    "run_floor",
    "run_ground_sweep",
    "run_model_study",
    "simulate",
    "to_mjcf",
    "to_urdf",
    "tracking_metrics",
    "walk_on_ground",
    "what_it_takes",
    "write_log",
    "write_plan",
]


def __getattr__(name: str):
    """Resolve an exported name on first use and cache it in the module (PEP 562)."""
    try:
        mod, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'exowalk' has no attribute {name!r}") from None
    value = getattr(import_module(mod), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # for type checkers and IDEs; nothing is imported at run time
    from exowalk.analysis.ground_targets import what_it_takes
    from exowalk.analysis.metrics import mae_deg, rmse_deg, tracking_metrics
    from exowalk.analysis.metrics import of_log as log_metrics
    from exowalk.config import ExowalkConfig, config_from_dict, config_to_toml, load_config
    from exowalk.control.registry import make_controller
    from exowalk.model import PlantModel, plant_model
    from exowalk.model.description import describe
    from exowalk.model.mjcf import to_mjcf
    from exowalk.model.urdf import to_urdf
    from exowalk.planning.gait import GaitPlan, plan_gait
    from exowalk.planning.io import write_plan
    from exowalk.reference import JointTrajectory, Reference
    from exowalk.sim.loop import SimLog, simulate
    from exowalk.studies.comparison import run_comparison
    from exowalk.studies.floor import run_floor
    from exowalk.studies.ground_walk import walk_on_ground
    from exowalk.studies.model_study import run_model_study
    from exowalk.studies.reproduce import reproduce
    from exowalk.studies.simulation import write_walk as write_log
    from exowalk.sweep.ground import run_ground_sweep
