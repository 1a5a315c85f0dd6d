"""Write a :class:`~exowalk.model.description.Description` as MuJoCo XML (MJCF).

Every number comes from the description (printed with 17 significant digits, so MuJoCo
and Pinocchio read the same doubles). Inertia is given explicitly (``inertiafromgeom=false``);
geoms are visual only (no contact, no mass). Each joint carries its drive: ``armature``
(reflected rotor inertia), ``damping`` (viscous), ``frictionloss`` (Coulomb) and its range.
One ``motor`` actuator per joint, in exowalk's joint order, with the torque limit as
``ctrlrange``, lets the exported file be driven on its own; exowalk's plant applies the
saturated torque and the disturbances as generalised forces (``qfrc_applied``) instead.

The ground model (``exowalk.model.ground``) adds, from the same writer: a ``freejoint``
named ``root`` on a floating base, the passive joints' ``stiffness``/``springref``, and with
a :class:`Floor` a floor plane; geoms marked ``contact`` then collide with the floor only
(``contype=1 conaffinity=0`` against the floor's ``contype=0 conaffinity=1``: no
self-collision), with the floor's friction and ``solref``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model.description import Description


def _f(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(x))


@dataclass(frozen=True)
class Floor:
    """The floor plane at z = 0 and the contact parameters of every contact geom."""

    friction: float = 0.8  # sliding; torsional and rolling friction keep MuJoCo's defaults
    timeconst: float = 0.005  # solref[0] [s]
    dampratio: float = 1.0  # solref[1]


INTEGRATORS = {"implicitfast": "implicitfast", "rk4": "RK4", "euler": "Euler", "implicit": "implicit"}


def to_mjcf(desc: Description, timestep: float = 0.0005, integrator: str = "implicitfast",
            floor: Floor | None = None) -> str:
    """The description as MJCF text for MuJoCo (what ``exowalk model export --format mjcf`` writes).

    Parameters
    ----------
    desc : Description
        From :func:`describe`.
    timestep : float, default 0.0005
        MuJoCo integration step [s].
    integrator : str, default "implicitfast"
        implicitfast, rk4, euler or implicit.
    floor : Floor, optional
        Add the floor plane and contact geoms (the ground plant); None: the suspended bench.

    Returns
    -------
    str
        An MJCF document; ``mujoco.MjModel.from_xml_string`` compiles it.
    """
    out = [
        f'<mujoco model="{desc.name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{timestep:.17g}" integrator="{INTEGRATORS[integrator]}" '
        f'gravity="0 0 {-desc.gravity:.17g}"/>',
        '  <default><geom contype="0" conaffinity="0" rgba="0.6 0.65 0.75 1"/></default>',
        "  <worldbody>",
        '    <light pos="0 -2 3" dir="0 0.6 -0.8"/>',
    ]
    contact = ""
    if floor is not None:
        sol = f'friction="{floor.friction:.17g} 0.005 0.0001" solref="{floor.timeconst:.17g} {floor.dampratio:.17g}"'
        contact = f' contype="1" conaffinity="0" condim="3" {sol}'
        out.append(f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" condim="3" '
                   f'{sol} rgba="0.8 0.8 0.8 1"/>')
    children: dict[str | None, list] = {}
    for lk in desc.links:
        children.setdefault(lk.parent, []).append(lk)

    def body(lk, depth: int) -> None:
        ind = "  " * depth
        out.append(f'{ind}<body name="{lk.name}" pos="{_f(lk.pos)}">')
        inn = lk.inertial
        I = inn.inertia
        out.append(
            f'{ind}  <inertial pos="{_f(inn.com)}" mass="{inn.mass:.17g}" '
            f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>'
        )
        if lk.parent is None and desc.floating:
            out.append(f'{ind}  <freejoint name="root"/>')
        j = lk.joint
        if j is not None:
            rng = f' range="{j.lower:.17g} {j.upper:.17g}"' if j.limited else ""
            spring = (f' stiffness="{j.stiffness:.17g}" springref="{j.springref:.17g}"'
                      if j.stiffness != 0.0 else "")
            out.append(
                f'{ind}  <joint name="{j.name}" type="hinge" axis="{_f(j.axis)}"{rng} '
                f'armature="{j.armature:.17g}" damping="{j.damping:.17g}" '
                f'frictionloss="{j.frictionloss:.17g}"{spring}/>'
            )
        for g in lk.geoms:
            name = f' name="{g.name}"' if g.name else ""
            col = contact if (g.contact and floor is not None) else ""
            if g.kind == "capsule":
                out.append(f'{ind}  <geom{name} type="capsule" size="{_f(g.size)}" fromto="{_f(g.fromto)}"{col}/>')
            else:
                out.append(f'{ind}  <geom{name} type="box" size="{_f(g.size)}" pos="{_f(g.pos)}"{col}/>')
        for name, pos in lk.sites:
            out.append(f'{ind}  <site name="{name}" pos="{_f(pos)}" size="0.01"/>')
        for ch in children.get(lk.name, []):
            body(ch, depth + 1)
        out.append(f"{ind}</body>")

    for root in children.get(None, []):
        body(root, 2)
    out.append("  </worldbody>")
    out.append("  <actuator>")
    for jn in JOINTS:
        j = desc.joint(jn)
        out.append(f'    <motor name="{jn}" joint="{jn}" ctrlrange="{-j.effort:.17g} {j.effort:.17g}"/>')
    out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def mujoco_model(desc: Description, timestep: float = 0.0005, integrator: str = "implicitfast",
                 floor: Floor | None = None) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(to_mjcf(desc, timestep, integrator, floor))
    except ValueError as err:  # MuJoCo's compiler error
        raise ExowalkError("model", f"MuJoCo rejected the model: {err}") from None
