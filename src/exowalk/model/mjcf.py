"""Write a :class:`~exowalk.model.description.Description` as MuJoCo XML (MJCF).

Every number comes from the description (printed with 17 significant digits, so MuJoCo
and Pinocchio read the same doubles). Inertia is given explicitly (``inertiafromgeom=false``);
geoms are visual only (no contact, no mass). Each joint carries its drive: ``armature``
(reflected rotor inertia), ``damping`` (viscous), ``frictionloss`` (Coulomb) and its range.
One ``motor`` actuator per joint, in exowalk's joint order, with the torque limit as
``ctrlrange``, lets the exported file be driven on its own; exowalk's plant applies the
saturated torque and the disturbances as generalised forces (``qfrc_applied``) instead.
"""

from __future__ import annotations

import mujoco
import numpy as np

from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.model.description import Description


def _f(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(x))


INTEGRATORS = {"implicitfast": "implicitfast", "rk4": "RK4", "euler": "Euler", "implicit": "implicit"}


def to_mjcf(desc: Description, timestep: float = 0.0005, integrator: str = "implicitfast") -> str:
    """The description as MJCF text for MuJoCo (what ``exowalk model export --format mjcf`` writes).

    Parameters
    ----------
    desc : Description
        From :func:`describe`.
    timestep : float, default 0.0005
        MuJoCo integration step [s].
    integrator : str, default "implicitfast"
        implicitfast, rk4, euler or implicit.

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
        j = lk.joint
        if j is not None:
            rng = f' range="{j.lower:.17g} {j.upper:.17g}"' if j.limited else ""
            out.append(
                f'{ind}  <joint name="{j.name}" type="hinge" axis="{_f(j.axis)}"{rng} '
                f'armature="{j.armature:.17g}" damping="{j.damping:.17g}" '
                f'frictionloss="{j.frictionloss:.17g}"/>'
            )
        for g in lk.geoms:
            if g.kind == "capsule":
                out.append(f'{ind}  <geom type="capsule" size="{_f(g.size)}" fromto="{_f(g.fromto)}"/>')
            else:
                out.append(f'{ind}  <geom type="box" size="{_f(g.size)}" pos="{_f(g.pos)}"/>')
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


def mujoco_model(desc: Description, timestep: float = 0.0005, integrator: str = "implicitfast") -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(to_mjcf(desc, timestep, integrator))
    except ValueError as err:  # MuJoCo's compiler error
        raise ExowalkError("model", f"MuJoCo rejected the model: {err}") from None
