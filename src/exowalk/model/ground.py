"""The exoskeleton + wearer on the ground: the same description, free-floating, with soles.

:func:`ground_description` turns :func:`~exowalk.model.describe` (the suspended bench model)
into the walking one without a number of its own for the legs:

- the pelvis is a free-floating base (a MuJoCo ``freejoint``) carrying the exoskeleton's hip
  base and the wearer's head-arms-trunk (:func:`~exowalk.model.upper_body.hat_inertial`,
  de Leva 1996), summed by the parallel-axis theorem;
- each shank's ``wearer foot`` and ``exo foot`` parts move to a foot link behind two passive
  ankle joints at the ankle site: pitch (``*ap``, + = dorsiflexion, axis -y) then roll
  (``*ar``, the hip roll's axis; + = the foot's sole turned like the hip's abduction), each a
  spring-damper (docs/interpretation.md, "Walking on the ground": Riener & Edrich 1999 for the
  pitch stiffness, the foot critically damped for the damping) about the angle that keeps the
  sole level for the reference posture (``plant.ground.ankle_rest = "foot_flat"``, the default:
  the plant applies that spring and the damper's moving-rest part, the model's joints carry the
  damping), or about neutral (``"neutral"``: the model's own springs). The roll
  joint stands for the wearer's subtalar joint and the exoskeleton's cuff and sole compliance:
  without it a rigid sole under a rolled leg stands on one edge;
- the sole is a contact box ``body.foot_length x body.foot_width`` (0.275 x 0.125 m) of
  ``plant.ground.sole_thickness``, centred under the ankle (the planner's support polygon is
  centred on the ankle too), its bottom ``body.ankle_height`` below the ankle;
- the hip yaw joints are held at zero: the description has none, so they are rigid;
- the leg, pelvis and trunk capsules collide with the floor too: their touching it is a fall.

With the soles flat and the pelvis upright, ``q_ap = q_kp - q_hp`` and ``q_ar = -q_hr``
(:func:`flat_foot_ankles`): pelvis -> Rx(q_hr) Ry(-q_hp) Ry(q_kp) Ry(-q_ap) Rx(q_ar) = I.

:func:`ground_model` compiles it for MuJoCo with the floor of ``plant.ground`` (friction,
contact ``solref``); :func:`pinocchio_ground` builds the same tree in Pinocchio with a
free-flyer root (the cross-checks' second engine).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.joints import JOINTS
from exowalk.model import PlantModel
from exowalk.model.anthropometry import DELEVA_REF_HEIGHT
from exowalk.model.description import Description, Geom, Inertial, JointSpec, Link, describe
from exowalk.model.drive import drive_params
from exowalk.model.mjcf import Floor, mujoco_model
from exowalk.model.upper_body import SUPR_ABOVE_MIDH, hat_inertial

ANKLE_PITCH_RANGE = (-0.87, 0.52)  # rad: 50 deg plantar- to 30 deg dorsiflexion
ANKLE_ROLL_RANGE = (-0.35, 0.35)  # rad
KNUCKLE_MASS = 1e-3  # kg of the foot carried by the link between the ankle's pitch and roll hinges


def _shift(inn: Inertial, dz: float) -> Inertial:
    return Inertial(inn.mass, inn.com + np.array([0.0, 0.0, dz]), inn.inertia)


def _about_axis(inn: Inertial, axis: np.ndarray) -> float:
    """Moment of inertia of ``inn`` about the line through the frame origin along ``axis``."""
    a = axis / np.linalg.norm(axis)
    c = inn.com
    d2 = float(c @ c - (c @ a) ** 2)
    return float(a @ inn.inertia @ a) + inn.mass * d2


def _passive(name: str, axis, k: float, c: float | None, inertia: float, rng, spring: float = 1.0) -> JointSpec:
    """A passive hinge: spring ``k`` about neutral (``spring = 0``: the plant applies it),
    damping ``c`` or, by default, the foot critically damped on it, c = 2 sqrt(k I)."""
    damping = 2.0 * math.sqrt(k * inertia) if c is None else float(c)
    return JointSpec(name=name, axis=tuple(float(a) for a in axis), lower=rng[0], upper=rng[1], limited=True,
                     armature=0.0, damping=damping, frictionloss=0.0, effort=0.0, velocity=math.inf,
                     stiffness=float(k) * spring, springref=0.0, actuated=False)


def ground_description(cfg: ExowalkConfig) -> Description:
    """The free-floating walking model of ``cfg`` (see the module docstring)."""
    desc = describe(cfg)
    b, gr = cfg.body, cfg.plant.ground
    base = desc.links[0]
    hat = hat_inertial(cfg)
    root = Inertial.combine([base.inertial, hat])
    w = 0.5 * b.hip_spacing
    trunk_top = 2.0 * float(hat.com[2])
    links: list[Link] = [dataclasses.replace(
        base, inertial=root, parts=(("exo hip base", base.inertial), ("wearer head-arms-trunk", hat)),
        geoms=(Geom("capsule", (0.05,), fromto=(0.0, -w, 0.0, 0.0, w, 0.0), contact=True, name="pelvis"),
               Geom("capsule", (0.12,), fromto=(0.0, 0.0, 0.15, 0.0, 0.0, trunk_top), contact=True,
                    name="trunk")))]
    ls, ha, th = b.shank_length, b.ankle_height, gr.sole_thickness
    # foot_flat: the springs act about a moving rest angle the plant applies (sim/ground.py)
    spring = 0.0 if gr.ankle_rest == "foot_flat" else 1.0
    for lk in desc.links[1:]:
        side = lk.name[0]
        caps = tuple(dataclasses.replace(g, contact=True, name=f"{lk.name}_{i}")
                     for i, g in enumerate(lk.geoms) if g.kind == "capsule")
        if not lk.name.endswith("_shank"):
            links.append(dataclasses.replace(lk, geoms=caps))
            continue
        leg = [(n, p) for n, p in lk.parts if "foot" not in n]
        foot = [(n, _shift(p, ls)) for n, p in lk.parts if "foot" in n]
        links.append(dataclasses.replace(lk, inertial=Inertial.combine([p for _, p in leg]), parts=tuple(leg),
                                         geoms=caps))
        foot_in = Inertial.combine([p for _, p in foot])
        # MuJoCo needs a mass on the link between the two ankle hinges: 1 g of the foot's,
        # at the foot's COM, so the total mass and (at neutral roll) the COM are unchanged
        mid = Inertial(KNUCKLE_MASS, foot_in.com, foot_in.inertia * (KNUCKLE_MASS / foot_in.mass))
        foot_rest = Inertial(foot_in.mass - KNUCKLE_MASS, foot_in.com,
                             foot_in.inertia * (1.0 - KNUCKLE_MASS / foot_in.mass))
        roll_axis = np.array(desc.joint(f"{side}hr").axis)
        pitch_axis = np.array([0.0, -1.0, 0.0])
        links.append(Link(
            name=f"{side}_ankle_link", parent=lk.name, pos=(0.0, 0.0, -ls),
            joint=_passive(f"{side}ap", pitch_axis, gr.ankle_stiffness, gr.ankle_damping,
                           _about_axis(foot_in, pitch_axis), ANKLE_PITCH_RANGE, spring),
            inertial=mid,
        ))
        links.append(Link(
            name=f"{side}_foot", parent=f"{side}_ankle_link", pos=(0.0, 0.0, 0.0),
            joint=_passive(f"{side}ar", roll_axis, gr.ankle_roll_stiffness, None,
                           _about_axis(foot_in, roll_axis), ANKLE_ROLL_RANGE, spring),
            inertial=foot_rest, parts=tuple(foot),
            geoms=(Geom("box", (0.5 * b.foot_length, 0.5 * b.foot_width, 0.5 * th), pos=(0.0, 0.0, -ha + 0.5 * th),
                        contact=True, name=f"{side}_sole"),),
            sites=((f"{side}_sole", (0.0, 0.0, -ha)),),
        ))
    z0 = b.thigh_length + b.shank_length + b.ankle_height
    return dataclasses.replace(desc, name=desc.name + "_ground", base_pos=(0.0, 0.0, z0), links=tuple(links),
                               floating=True)


_J = {j: JOINTS.index(j) for j in JOINTS}


def flat_foot_ankles(q: np.ndarray) -> np.ndarray:
    """Ankle angles (lap, lar, rap, rar) that put both soles flat for an upright pelvis and
    joint angles ``q`` (exowalk order; (6,) or a path (n, 6) -> (4,) or (n, 4)):
    q_ap = q_kp - q_hp, q_ar = -q_hr."""
    q = np.asarray(q, float)
    return np.stack([q[..., _J["lkp"]] - q[..., _J["lhp"]], -q[..., _J["lhr"]], q[..., _J["rkp"]] - q[..., _J["rhp"]],
                     -q[..., _J["rhr"]]], axis=-1)


ANKLES = ("lap", "lar", "rap", "rar")


@dataclass(frozen=True, eq=False)
class GroundModel(PlantModel):
    """The compiled ground model: the :class:`PlantModel` maps plus the free joint, the
    ankles, the bodies and geoms the plant reads. ``weight`` [N] = total mass x g."""

    ankle_qpos: np.ndarray = None  # type: ignore[assignment]  # (4,) in ANKLES order
    ankle_dof: np.ndarray = None  # type: ignore[assignment]
    pelvis_body: int = 0
    foot_bodies: tuple[int, int] = (0, 0)  # left, right
    sole_geoms: tuple[int, int] = (0, 0)
    mass: float = 0.0
    weight: float = 0.0
    shoulder_height: float = 0.0  # shoulder-joint centres above the hip axis [m] (the crutch rule's lever)


def floor_of(cfg: ExowalkConfig) -> Floor:
    gr = cfg.plant.ground
    return Floor(friction=gr.friction, timeconst=gr.contact_timeconst, dampratio=gr.contact_dampratio)


def ground_model(cfg: ExowalkConfig, desc: Description | None = None) -> GroundModel:
    """Compile :func:`ground_description` for MuJoCo with the floor of ``plant.ground``."""
    from exowalk.errors import ExowalkError

    if cfg.plant.user_model is not None:
        raise ExowalkError("plant.condition", "the ground model is built from the built-in description; "
                           "plant.user_model is not supported on the ground yet")
    if cfg.plant.ground.contact_timeconst < 2.0 * cfg.plant.timestep:
        raise ExowalkError("plant.ground.contact_timeconst",
                           f"must be at least two MuJoCo steps ({2 * cfg.plant.timestep:g} s), "
                           f"got {cfg.plant.ground.contact_timeconst:g} s")
    desc = ground_description(cfg) if desc is None else desc
    m = mujoco_model(desc, cfg.plant.timestep, cfg.plant.integrator, floor_of(cfg))
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
    aid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ANKLES]
    body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    geom = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
    mass = float(m.body_mass[1:].sum())
    return GroundModel(
        mj=m,
        qpos_index=np.array([m.jnt_qposadr[i] for i in jid]),
        dof_index=np.array([m.jnt_dofadr[i] for i in jid]),
        drive=drive_params(cfg.plant.drive),
        description=desc,
        joint_names={j: j for j in JOINTS},
        ankle_qpos=np.array([m.jnt_qposadr[i] for i in aid]),
        ankle_dof=np.array([m.jnt_dofadr[i] for i in aid]),
        pelvis_body=body("pelvis"),
        foot_bodies=(body("l_foot"), body("r_foot")),
        sole_geoms=(geom("l_sole"), geom("r_sole")),
        mass=mass,
        weight=mass * cfg.plant.gravity,
        shoulder_height=SUPR_ABOVE_MIDH * cfg.body.height / DELEVA_REF_HEIGHT,
    )


def crutch_gains(cfg: ExowalkConfig, gm: GroundModel) -> tuple[float, float, float, float]:
    """(K, D, K_r, D_r) of the crutch spring: the configured values, else the rule of
    :class:`~exowalk.config.plant.CrutchConfig` (K = load_at_fall W / fall_distance,
    D = 2 sqrt(K m), K_r = K L^2, D_r = D L^2 with L the shoulders' height above the hips,
    where the crutches' forces enter the body through the arms)."""
    cr, gr = cfg.plant.ground.crutch, cfg.plant.ground
    k = cr.stiffness if cr.stiffness is not None else cr.load_at_fall * gm.weight / gr.fall_distance
    d = cr.damping if cr.damping is not None else 2.0 * math.sqrt(k * gm.mass)
    L2 = gm.shoulder_height ** 2
    kr = cr.rot_stiffness if cr.rot_stiffness is not None else k * L2
    dr = cr.rot_damping if cr.rot_damping is not None else d * L2
    return float(k), float(d), float(kr), float(dr)


def pinocchio_ground(desc: Description):
    """The same tree in Pinocchio: a free-flyer root at the pelvis, revolute joints about the
    description's axes (the drives' armature on the six driven joints). Returns
    ``(model, q_index, v_index)`` with ``q_index``/``v_index`` of ``JOINTS + ANKLES``."""
    import pinocchio as pin

    m = pin.Model()
    m.name = desc.name
    m.gravity.linear = np.array([0.0, 0.0, -desc.gravity])
    base = desc.links[0]
    jid = {base.name: m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")}

    def inertia(inn: Inertial):
        return pin.Inertia(inn.mass, inn.com.copy(), inn.inertia.copy())

    m.appendBodyToJoint(jid[base.name], inertia(base.inertial), pin.SE3.Identity())
    arm = np.zeros(0)
    for lk in desc.links[1:]:
        j = lk.joint
        place = pin.SE3(np.eye(3), np.array(lk.pos, dtype=float))
        jid[lk.name] = m.addJoint(jid[lk.parent], pin.JointModelRevoluteUnaligned(np.array(j.axis, float)),
                                  place, j.name)
        m.appendBodyToJoint(jid[lk.name], inertia(lk.inertial), pin.SE3.Identity())
    arm = np.zeros(m.nv)
    for lk in desc.links[1:]:
        arm[m.idx_vs[m.getJointId(lk.joint.name)]] = lk.joint.armature
    m.armature = arm
    names = list(JOINTS) + list(ANKLES)
    qi = np.array([m.idx_qs[m.getJointId(n)] for n in names])
    vi = np.array([m.idx_vs[m.getJointId(n)] for n in names])
    return m, qi, vi
