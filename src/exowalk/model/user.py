"""A user's own exoskeleton, from a URDF or MJCF file, with the six joints mapped by name.

``cfg.plant.user_model = {path = "my_exo.urdf", joints = {lhp = "left_hip_flex", ...},
signs = {lkp = -1, ...}}`` (``examples/my_exo/``, ``docs/own-exoskeleton.md``).
The file's masses, inertias, axes and joint damping are used as they are. exowalk's signs
(hip pitch and knee + = flexion, hip roll + = abduction) are reached through ``signs``: a joint
whose file turns the other way (``-1``) is loaded with its axis negated and its range
mirrored, ``(lo, hi) -> (-hi, -lo)`` (and ``ref``/``springref`` negated), so that the
compiled model, the log and the controllers all speak exowalk's convention; for such a joint
the exowalk angle is minus the file's angle and the exowalk torque minus the file's torque.
Signs of -1 are supported for a URDF (MuJoCo and Pinocchio read the same flipped axes); an
MJCF must carry exowalk's axes itself. The drive's torque limit comes from ``cfg.plant.drive``,
and so does the armature (reflected rotor inertia) of a URDF, which has no field for it (an
MJCF keeps its own). Checks, each a clear :class:`~exowalk.errors.ExowalkError`: the file
exists and parses, every mapped joint exists and is a hinge, no mass or principal inertia is
negative.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from exowalk.config.plant import UserModelConfig
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS

FIELD = "plant.user_model"


def _kind(path: Path) -> str:
    return "urdf" if path.suffix.lower() == ".urdf" else "mjcf"


def _check_masses(root: ET.Element, kind: str, path: Path) -> None:
    def bad(what: str, owner: str, val: str) -> ExowalkError:
        return ExowalkError(f"{FIELD}.path", f"{path.name}: {owner} has a negative {what} ({val})")

    if kind == "urdf":
        for link in root.iter("link"):
            name = link.get("name", "?")
            m = link.find("inertial/mass")
            if m is not None and float(m.get("value", "0")) < 0:
                raise bad("mass", f"link {name!r}", m.get("value"))
            I = link.find("inertial/inertia")
            if I is not None:
                for k in ("ixx", "iyy", "izz"):
                    if float(I.get(k, "0")) < 0:
                        raise bad(f"inertia {k}", f"link {name!r}", I.get(k))
        return
    for el in root.iter():
        owner = f"{el.tag} {el.get('name', '')!r}".strip()
        if el.tag in ("inertial", "geom", "body") and el.get("mass") is not None and float(el.get("mass")) < 0:
            raise bad("mass", owner, el.get("mass"))
        for attr, n in (("diaginertia", 3), ("fullinertia", 3)):
            if el.get(attr) is not None:
                vals = [float(x) for x in el.get(attr).split()][:n]
                if any(v < 0 for v in vals):
                    raise bad(attr, owner, el.get(attr))


def _one_line(err: Exception) -> str:
    return "; ".join(line.strip() for line in str(err).splitlines() if line.strip())


def _signs(ucfg: UserModelConfig) -> dict[str, int]:
    """exowalk joint -> +1 / -1 (unset joints: +1)."""
    given = getattr(ucfg, "signs", None) or {}
    return {j: int(given.get(j, 1)) for j in JOINTS}


def _check(ucfg: UserModelConfig) -> tuple[Path, str, ET.Element]:
    path = Path(ucfg.path)
    if not path.is_file():
        raise ExowalkError(f"{FIELD}.path", f"no such file: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ExowalkError(f"{FIELD}.path", f"{path.name} is not valid XML: {err}") from None
    kind = _kind(path)
    if kind == "urdf" and root.tag != "robot":
        raise ExowalkError(f"{FIELD}.path", f"{path.name}: a URDF's root element must be <robot>")
    if kind == "mjcf" and root.tag != "mujoco":
        raise ExowalkError(f"{FIELD}.path", f"{path.name}: an MJCF's root element must be <mujoco>")
    _check_masses(root, kind, path)
    # joint names first: a clearer message than MuJoCo's
    declared = [j.get("name") for j in root.iter("joint") if j.get("name")]
    for j in JOINTS:
        name = ucfg.joints[j]
        if name not in declared:
            raise ExowalkError(
                f"{FIELD}.joints.{j}",
                f"no joint named {name!r} in {path.name}; its joints: {', '.join(declared) or 'none'}",
            )
    flipped = [j for j, sgn in _signs(ucfg).items() if sgn < 0]
    if flipped and kind == "mjcf":
        raise ExowalkError(f"{FIELD}.signs", f"signs of -1 ({', '.join(flipped)}) are supported for a URDF; "
                           f"in the MJCF {path.name}, negate those joints' axis instead")
    return path, kind, root


def user_spec(ucfg: UserModelConfig) -> "mujoco.MjSpec":
    """The user's file as a MuJoCo spec, checked, with the joints of sign -1 flipped."""
    path, kind, _ = _check(ucfg)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        raise ExowalkError(f"{FIELD}.path", f"MuJoCo rejected {path.name}: {_one_line(err)}") from None
    if kind == "urdf":
        # keep links on fixed joints as bodies (MuJoCo would fuse the pelvis into the world and
        # drop its mass): the model's mass is the URDF's, and every link keeps its name
        spec.compiler.fusestatic = False
    for j, sgn in _signs(ucfg).items():
        if sgn > 0:
            continue
        js = spec.joint(ucfg.joints[j])
        js.axis = -np.asarray(js.axis)
        lo, hi = js.range
        js.range = [-hi, -lo]
        js.ref, js.springref = -js.ref, -js.springref
    return spec


def load_user_mujoco(ucfg: UserModelConfig) -> tuple[mujoco.MjModel, dict[str, str]]:
    """The user's model in MuJoCo and the exowalk-joint -> model-joint name map."""
    path = Path(ucfg.path)
    spec = user_spec(ucfg)
    try:
        m = spec.compile()
    except ValueError as err:
        raise ExowalkError(f"{FIELD}.path", f"MuJoCo rejected {path.name}: {_one_line(err)}") from None
    for j in JOINTS:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, ucfg.joints[j])
        if jid < 0:
            raise ExowalkError(f"{FIELD}.joints.{j}", f"no joint named {ucfg.joints[j]!r} in the compiled model")
        if m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ExowalkError(f"{FIELD}.joints.{j}", f"joint {ucfg.joints[j]!r} must be a revolute (hinge) joint")
    if np.any(m.body_mass < 0):
        raise ExowalkError(f"{FIELD}.path", f"{path.name}: a body has a negative mass")
    return m, dict(ucfg.joints)


def user_mjcf(cfg) -> str:
    """The user's model as the MJCF the simulator compiles (``exowalk model export --format mjcf``):
    flipped joints, ``cfg.plant``'s timestep, integrator and gravity, and for a URDF the
    configured drive's armature."""
    from exowalk.model.drive import drive_params
    from exowalk.model.mjcf import INTEGRATORS

    ucfg = cfg.plant.user_model
    spec = user_spec(ucfg)
    spec.option.timestep = cfg.plant.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + INTEGRATORS[cfg.plant.integrator].upper())
    spec.option.gravity = [0.0, 0.0, -cfg.plant.gravity]
    if _kind(Path(ucfg.path)) == "urdf":
        for j, a in zip(JOINTS, drive_params(cfg.plant.drive).armature):
            spec.joint(ucfg.joints[j]).armature = float(a)
    return spec.to_xml()


def flipped_urdf(ucfg: UserModelConfig) -> str:
    """The URDF text with the joints of sign -1 flipped (axis negated, limits mirrored)."""
    path = Path(ucfg.path)
    text = path.read_text()
    flip = {ucfg.joints[j] for j, sgn in _signs(ucfg).items() if sgn < 0}
    if not flip:
        return text
    root = ET.fromstring(text)
    for el in root.iter("joint"):
        if el.get("name") not in flip or el.find("parent") is None:
            continue
        ax = el.find("axis")
        if ax is None:
            ax = ET.SubElement(el, "axis", xyz="1 0 0")  # URDF's default axis
        ax.set("xyz", " ".join(repr(-float(v) + 0.0) for v in ax.get("xyz", "1 0 0").split()))
        lim = el.find("limit")
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            lo, hi = float(lim.get("lower")), float(lim.get("upper"))
            lim.set("lower", repr(-hi)), lim.set("upper", repr(-lo))
    return ET.tostring(root, encoding="unicode")


def load_user_pinocchio(ucfg: UserModelConfig, gravity: float, armature=None):
    """The user's model in Pinocchio (URDF or MJCF), as a :class:`PinocchioModel`.

    A URDF cannot carry the drive's reflected rotor inertia: ``armature`` (6,) in exowalk's
    joint order (the configured drive's) is set on the URDF's joints; an MJCF keeps its own."""
    import pinocchio as pin

    from exowalk.model.urdf import PinocchioModel, pinocchio_from_urdf

    path = Path(ucfg.path)
    if _kind(path) == "urdf":
        arm = {ucfg.joints[j]: a for j, a in zip(JOINTS, armature)} if armature is not None else None
        return pinocchio_from_urdf(flipped_urdf(ucfg), gravity, arm, dict(ucfg.joints))
    model = pin.buildModelFromMJCF(str(path))
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    qi = [model.idx_qs[model.getJointId(ucfg.joints[j])] for j in JOINTS]
    vi = [model.idx_vs[model.getJointId(ucfg.joints[j])] for j in JOINTS]
    return PinocchioModel(model, np.array(qi), np.array(vi))
