"""Write a :class:`~exowalk.model.description.Description` as URDF and load it in Pinocchio.

The URDF holds the same numbers as the MJCF (17 significant digits). A fixed joint puts
the pelvis at ``base_pos`` in a ``world`` link. URDF has no field for the reflected rotor
inertia, so :func:`pinocchio_model` sets Pinocchio's ``model.armature`` from the description;
``<dynamics damping friction>`` and ``<limit effort velocity>`` carry the drive.

Pinocchio's rigid-body quantities then match MuJoCo's:
    M_mj(q) = M_rb(q) + diag(armature),   qfrc_bias_mj(q, v) = rnea(q, v, 0) = C(q, v) v + G(q).
(Pinocchio >= 3 adds the armature inside ``crba``; :func:`mass_matrix` handles either.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exowalk.joints import JOINTS
from exowalk.model.description import Description


def _f(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(x))


def to_urdf(desc: Description) -> str:
    """The description as URDF text (what ``exowalk model export --format urdf`` writes).

    Parameters
    ----------
    desc : Description
        From :func:`describe`.

    Returns
    -------
    str
        A URDF document with the same links, inertials [kg, m, kg m^2], axes, ranges [rad],
        friction and torque limits [N m]; Pinocchio and MuJoCo both read it. URDF has no
        field for the drive's armature: :func:`plant_model` adds it from ``cfg.plant.drive``.
    """
    out = [
        '<?xml version="1.0"?>',
        f'<robot name="{desc.name}">',
        '  <link name="world"/>',
    ]
    for lk in desc.links:
        inn = lk.inertial
        I = inn.inertia
        out += [
            f'  <link name="{lk.name}">',
            "    <inertial>",
            f'      <origin xyz="{_f(inn.com)}" rpy="0 0 0"/>',
            f'      <mass value="{inn.mass:.17g}"/>',
            f'      <inertia ixx="{I[0, 0]:.17g}" ixy="{I[0, 1]:.17g}" ixz="{I[0, 2]:.17g}" '
            f'iyy="{I[1, 1]:.17g}" iyz="{I[1, 2]:.17g}" izz="{I[2, 2]:.17g}"/>',
            "    </inertial>",
        ]
        for g in lk.geoms:
            if g.kind == "capsule":
                a, b = np.array(g.fromto[:3]), np.array(g.fromto[3:])
                length = float(np.linalg.norm(b - a))
                mid = (a + b) / 2
                # capsules here run along z or y; URDF cylinders run along z
                rpy = "1.5707963267948966 0 0" if abs(b[1] - a[1]) > abs(b[2] - a[2]) else "0 0 0"
                out += [
                    "    <visual>",
                    f'      <origin xyz="{_f(mid)}" rpy="{rpy}"/>',
                    f'      <geometry><cylinder radius="{g.size[0]:.17g}" length="{length:.17g}"/></geometry>',
                    "    </visual>",
                ]
            else:
                out += [
                    "    <visual>",
                    f'      <origin xyz="{_f(g.pos)}" rpy="0 0 0"/>',
                    f'      <geometry><box size="{_f(2 * np.array(g.size))}"/></geometry>',
                    "    </visual>",
                ]
        out.append("  </link>")
    for lk in desc.links:
        if lk.joint is None:
            out += [
                f'  <joint name="{lk.name}_fixed" type="fixed">',
                '    <parent link="world"/>' if lk.parent is None else f'    <parent link="{lk.parent}"/>',
                f'    <child link="{lk.name}"/>',
                f'    <origin xyz="{_f(lk.pos)}" rpy="0 0 0"/>',
                "  </joint>",
            ]
            continue
        j = lk.joint
        lo, hi = (j.lower, j.upper) if j.limited else (-1e3, 1e3)
        out += [
            f'  <joint name="{j.name}" type="revolute">',
            f'    <parent link="{lk.parent}"/>',
            f'    <child link="{lk.name}"/>',
            f'    <origin xyz="{_f(lk.pos)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_f(j.axis)}"/>',
            f'    <limit lower="{lo:.17g}" upper="{hi:.17g}" effort="{j.effort:.17g}" velocity="{j.velocity:.17g}"/>',
            f'    <dynamics damping="{j.damping:.17g}" friction="{j.frictionloss:.17g}"/>',
            "  </joint>",
        ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


@dataclass(frozen=True, eq=False)
class PinocchioModel:
    """A Pinocchio model with index maps to exowalk's joint order.

    ``q_index[i]`` / ``v_index[i]`` is where exowalk joint ``JOINTS[i]`` sits in Pinocchio's
    q / v vectors. ``to_pin(x)`` / ``from_pin(x)`` convert vectors between the two orders.
    """

    model: object  # pinocchio.Model
    q_index: np.ndarray
    v_index: np.ndarray

    def to_pin(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.v_index] = x
        return out

    def from_pin(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x)[self.v_index]


def pinocchio_from_urdf(urdf: str, gravity: float, armature_by_joint: dict[str, float] | None = None,
                        joint_names: dict[str, str] | None = None) -> PinocchioModel:
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    names = joint_names or {j: j for j in JOINTS}
    qi, vi = [], []
    for j in JOINTS:
        jid = model.getJointId(names[j])
        qi.append(model.idx_qs[jid])
        vi.append(model.idx_vs[jid])
    if armature_by_joint:
        arm = np.array(model.armature)
        for jname, a in armature_by_joint.items():
            arm[model.idx_vs[model.getJointId(jname)]] = a
        model.armature = arm
    return PinocchioModel(model, np.array(qi), np.array(vi))


def pinocchio_model(desc: Description) -> PinocchioModel:
    """Pinocchio model of the description, armature included (crba does not add it)."""
    arm = {lk.joint.name: lk.joint.armature for lk in desc.links if lk.joint is not None}
    return pinocchio_from_urdf(to_urdf(desc), desc.gravity, arm)


def _crba_adds_armature(model) -> bool:
    import pinocchio as pin

    probe = pin.Model(model)
    probe.armature = np.ones(model.nv)
    with_arm = pin.crba(probe, probe.createData(), pin.neutral(probe))
    probe.armature = np.zeros(model.nv)
    without = pin.crba(probe, probe.createData(), pin.neutral(probe))
    return bool(abs(with_arm[0, 0] - without[0, 0] - 1.0) < 1e-9)


def mass_matrix(pm: PinocchioModel, q: np.ndarray) -> np.ndarray:
    """M(q) + diag(armature) in exowalk's joint order, for ``q`` in exowalk's order."""
    import pinocchio as pin

    m = pm.model
    M = np.array(pin.crba(m, m.createData(), pm.to_pin(q)))
    M = np.triu(M) + np.triu(M, 1).T  # some versions fill only the upper triangle
    if not _crba_adds_armature(m):
        M += np.diag(m.armature)
    return M[np.ix_(pm.v_index, pm.v_index)]


def bias(pm: PinocchioModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, v) v + G(q) = rnea(q, v, 0), in exowalk's joint order."""
    import pinocchio as pin

    m = pm.model
    tau = pin.rnea(m, m.createData(), pm.to_pin(q), pm.to_pin(v), np.zeros(m.nv))
    return np.asarray(tau)[pm.v_index]


def gravity(pm: PinocchioModel, q: np.ndarray) -> np.ndarray:
    """G(q) in exowalk's joint order."""
    import pinocchio as pin

    m = pm.model
    return np.asarray(pin.computeGeneralizedGravity(m, m.createData(), pm.to_pin(q)))[pm.v_index]
