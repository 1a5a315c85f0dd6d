"""One description, two engines: MuJoCo and Pinocchio agree; the model's signs and masses."""

import mujoco
import numpy as np
import pytest

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.joints import INDEX, JOINTS
from exowalk.model import describe, plant_model, to_mjcf, to_urdf
from exowalk.model.anthropometry import segment
from exowalk.model.urdf import bias, gravity, mass_matrix, pinocchio_model


def _mj_state(pm, q, v):
    d = mujoco.MjData(pm.mj)
    d.qpos[pm.qpos_index] = q
    d.qvel[pm.dof_index] = v
    mujoco.mj_forward(pm.mj, d)
    return d


def _mj_M(pm, d):
    M = np.zeros((pm.mj.nv, pm.mj.nv))
    mujoco.mj_fullM(pm.mj, d, M)
    return M[np.ix_(pm.dof_index, pm.dof_index)]


def _random_states(n, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-1.5, 1.5, 6), rng.uniform(-3, 3, 6)


def test_mass_matrix_and_bias_agree():
    cfg = ExowalkConfig()
    pm = plant_model(cfg)
    pin = pinocchio_model(pm.description)
    for q, v in _random_states(25):
        d = _mj_state(pm, q, v)
        Mm, Mp = _mj_M(pm, d), mass_matrix(pin, q)
        assert np.allclose(Mm, Mm.T)
        assert np.max(np.abs(Mm - Mp)) <= 1e-8 * np.max(np.abs(Mm))
        bm, bp = d.qfrc_bias[pm.dof_index], bias(pin, q, v)
        assert np.max(np.abs(bm - bp)) <= 1e-8 * max(np.max(np.abs(bm)), 1.0)


def test_armature_is_reflected_rotor_inertia():
    cfg = ExowalkConfig()
    drv = cfg.plant.drive
    pm = plant_model(cfg)
    expect = drv.rotor_inertia * drv.ratio**2
    assert np.allclose(pm.mj.dof_armature[pm.dof_index], expect, rtol=1e-15)
    pin = pinocchio_model(pm.description)
    assert np.allclose(np.asarray(pin.model.armature)[pin.v_index], expect, rtol=1e-15)
    # the armature adds exactly to the diagonal of M (rigid-body M without it)
    q = np.zeros(6)
    cfg0 = config_from_dict({"plant": {"drive": {"rotor_inertia": 0.0}}})
    pm0 = plant_model(cfg0)
    M, M0 = _mj_M(pm, _mj_state(pm, q, q)), _mj_M(pm0, _mj_state(pm0, q, q))
    assert np.allclose(M - M0, np.eye(6) * expect, atol=1e-12)


def test_segment_masses_are_wearer_plus_exo():
    cfg = ExowalkConfig()
    desc = describe(cfg)
    b, exo = cfg.body, cfg.plant.exo
    th = segment("thigh", b.mass, b.thigh_length).mass
    sh = segment("shank", b.mass, b.shank_length).mass
    ft = 0.0137 * b.mass
    for side in "lr":
        assert desc.link(f"{side}_thigh").inertial.mass == pytest.approx(th + exo.upper_leg_mass, rel=1e-12)
        assert desc.link(f"{side}_shank").inertial.mass == pytest.approx(
            sh + ft + exo.lower_leg_mass + exo.foot_mass, rel=1e-12
        )
    assert th == pytest.approx(10.34, abs=0.01) and sh == pytest.approx(3.16, abs=0.01)
    # MuJoCo reads the description's masses
    pm = plant_model(cfg)
    for lk in desc.links[1:]:
        bid = mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_BODY, lk.name)
        assert pm.mj.body_mass[bid] == pytest.approx(lk.inertial.mass, rel=1e-14)


def test_combined_inertia_parallel_axis():
    """Two point-like masses: I about the common COM has the closed form m1 m2/(m1+m2) d^2."""
    from exowalk.model.description import Inertial

    a = Inertial(2.0, (0, 0, 0), np.zeros((3, 3)))
    b = Inertial(3.0, (0, 0, -0.5), np.zeros((3, 3)))
    c = Inertial.combine([a, b])
    assert c.mass == 5.0 and np.allclose(c.com, [0, 0, -0.3])
    red = 2 * 3 / 5 * 0.25
    assert np.allclose(np.diag(c.inertia), [red, red, 0.0])


def _site(pm, d, name):
    return d.site_xpos[mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_SITE, name)].copy()


@pytest.mark.parametrize("side", ["l", "r"])
def test_joint_signs(side):
    """+ hip pitch = flexion: knee forward; + knee = flexion: ankle behind the knee;
    + hip roll = abduction: the leg moves away from the body's midline."""
    pm = plant_model(ExowalkConfig())
    z = np.zeros(6)

    def pose(**kw):
        q = z.copy()
        for k, v in kw.items():
            q[INDEX[k]] = v
        return _mj_state(pm, q, z)

    d0 = pose()
    hip, knee0 = _site(pm, d0, f"{side}_hip"), _site(pm, d0, f"{side}_knee")
    assert knee0[2] < hip[2] and abs(knee0[0] - hip[0]) < 1e-12
    d = pose(**{f"{side}hp": 0.5})
    assert _site(pm, d, f"{side}_knee")[0] > hip[0] + 0.1
    d = pose(**{f"{side}kp": 0.5})
    assert _site(pm, d, f"{side}_ankle")[0] < _site(pm, d, f"{side}_knee")[0] - 0.1
    d = pose(**{f"{side}hr": 0.3})
    outward = 1.0 if side == "l" else -1.0
    assert outward * (_site(pm, d, f"{side}_knee")[1] - hip[1]) > 0.05
    # hip sits on the correct side of the pelvis
    assert outward * hip[1] > 0


def test_gravity_torque_signs():
    """Flexed hip: gravity pulls the leg back (G > 0 needed to hold it); flexed knee likewise."""
    cfg = ExowalkConfig()
    pin = pinocchio_model(describe(cfg))
    q = np.zeros(6)
    q[INDEX["lhp"]] = 0.4
    q[INDEX["rkp"]] = 0.4
    G = gravity(pin, q)
    assert G[INDEX["lhp"]] > 10.0 and G[INDEX["rkp"]] > 2.0
    assert abs(G[INDEX["rhp"]] + 0.0) < G[INDEX["lhp"]]


def test_exports_load_in_both_engines(tmp_path):
    import pinocchio

    desc = describe(ExowalkConfig())
    m = mujoco.MjModel.from_xml_string(to_mjcf(desc))
    assert m.nu == 6 and [m.actuator(i).name for i in range(6)] == list(JOINTS)
    model = pinocchio.buildModelFromXML(to_urdf(desc))
    assert model.nq == 6
    # MuJoCo's own URDF parser reads the same moving masses (it fuses the fixed pelvis away)
    mu = mujoco.MjModel.from_xml_string(to_urdf(desc))
    assert mu.body_mass.sum() == pytest.approx(desc.moving_mass(), rel=1e-12)
    assert m.body_mass.sum() == pytest.approx(desc.moving_mass() + desc.links[0].inertial.mass, rel=1e-12)


def test_pinocchio_forward_kinematics_matches_mujoco():
    import pinocchio

    pm = plant_model(ExowalkConfig())
    pin = pinocchio_model(pm.description)
    data = pin.model.createData()
    for q, v in _random_states(5, seed=4):
        d = _mj_state(pm, q, v)
        pinocchio.forwardKinematics(pin.model, data, pin.to_pin(q))
        for side in "lr":
            bid = mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_BODY, f"{side}_shank")
            jid = pin.model.getJointId(f"{side}kp")
            assert np.allclose(d.xpos[bid], data.oMi[jid].translation, atol=1e-12)
            assert np.allclose(d.xmat[bid].reshape(3, 3), data.oMi[jid].rotation, atol=1e-12)
