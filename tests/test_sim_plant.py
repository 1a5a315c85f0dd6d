"""The MuJoCo plant: energy, gravity compensation from Pinocchio, saturation, bad input."""

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from exowalk.config import config_from_dict
from exowalk.errors import ExowalkError
from exowalk.model import plant_model
from exowalk.model.urdf import gravity, pinocchio_model
from exowalk.sim.plant import MujocoPlant, substeps

FRICTIONLESS = {
    "drive": {"viscous": [0.0] * 6, "coulomb": [0.0] * 6, "torque_limit": [1000.0] * 6},
    "limits": {"enabled": False},
    "disturbance": {"enabled": False},
}


def _cfg(**plant):
    return config_from_dict({"plant": {**FRICTIONLESS, **plant}})


def _energy_drift(integrator: str, dt: float, duration: float = 0.3) -> float:
    """max |E(t) - E(0)| / KE(0) with zero torque, no friction, no damping."""
    cfg = _cfg(timestep=dt, integrator=integrator)
    pm = plant_model(cfg)
    m, d = pm.mj, mujoco.MjData(pm.mj)
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d.qpos[pm.qpos_index] = [0.6, 0.8, -0.3, 0.4, 0.2, -0.1]
    d.qvel[pm.dof_index] = [1.0, -1.0, 0.5, 2.0, -1.0, 0.3]
    mujoco.mj_forward(m, d)
    e0, ke0 = d.energy.sum(), d.energy[1]
    worst = 0.0
    for _ in range(int(round(duration / dt))):
        mujoco.mj_step(m, d)
        worst = max(worst, abs(d.energy.sum() - e0))
    return worst / ke0


def test_energy_conserved_to_integrator_order():
    # RK4: tiny drift, shrinking by ~2^3..2^4 per halving of the step
    a, b = _energy_drift("rk4", 2e-4), _energy_drift("rk4", 1e-4)
    assert b < 1e-10
    assert a / b > 6.0
    # implicitfast (first order): drift halves with the step
    c, e = _energy_drift("implicitfast", 2e-4), _energy_drift("implicitfast", 1e-4)
    assert e < 1e-3
    assert 1.6 < c / e < 2.5


def test_pinocchio_gravity_holds_a_random_pose():
    cfg = _cfg()
    plant = MujocoPlant(cfg, horizon=1.0)
    pin = pinocchio_model(plant.pm.description)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q0 = rng.uniform([-0.3, 0.0, -0.3, 0.0, -0.25, -0.25], [1.2, 1.5, 1.2, 1.5, 0.25, 0.25])
        plant.reset(q0)
        g = gravity(pin, q0)
        assert np.abs(g).max() > 5.0  # a pose gravity really acts on
        for _ in range(500):  # 0.5 s
            plant.apply(g)
            plant.advance()
        assert np.abs(plant.q - q0).max() < 1e-7
        assert np.abs(plant.dq).max() < 1e-6
        # and without it the leg falls
        plant.reset(q0)
        for _ in range(100):
            plant.apply(np.zeros(6))
            plant.advance()
        assert np.abs(plant.q - q0).max() > 1e-3


def test_saturation_is_applied_and_counted():
    cfg = config_from_dict({"plant": {"drive": {"torque_limit": [5.0, 6.0, 7.0, 8.0, 9.0, 10.0]}}})
    plant = MujocoPlant(cfg, horizon=1.0)
    plant.reset(np.zeros(6))
    tau = np.array([100.0, -100.0, 3.0, 8.0, -9.5, 0.0])
    out = plant.apply(tau)
    assert np.array_equal(out, [5.0, -6.0, 3.0, 8.0, -9.0, 0.0])
    assert np.array_equal(plant.saturated_ticks, [1, 1, 0, 0, 1, 0])
    plant.advance()
    plant.apply(tau)
    assert np.array_equal(plant.saturated_ticks, [2, 2, 0, 0, 2, 0])


def test_default_torque_limit_from_the_motor():
    cfg = config_from_dict({})
    d = cfg.plant.drive
    plant = MujocoPlant(cfg, horizon=1.0)
    assert np.allclose(plant.torque_limit, d.peak_current * d.torque_constant * d.ratio * d.efficiency)


@pytest.mark.parametrize("bad", [np.array([0, 0, np.nan, 0, 0, 0.0]), np.array([np.inf] + [0.0] * 5)])
def test_non_finite_torque_is_an_error(bad):
    plant = MujocoPlant(config_from_dict({}), horizon=1.0)
    plant.reset(np.zeros(6))
    with pytest.raises(ExowalkError, match="not finite"):
        plant.apply(bad)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((6, 1)), [0.0] * 6])
def test_wrong_shape_torque_is_an_error(bad):
    plant = MujocoPlant(config_from_dict({}), horizon=1.0)
    plant.reset(np.zeros(6))
    with pytest.raises(ExowalkError, match="shape"):
        plant.apply(bad)


def test_timestep_must_divide_the_period():
    assert substeps(0.001, 0.0005) == 2 and substeps(0.001, 0.001) == 1 and substeps(0.001, 0.0001) == 10
    with pytest.raises(ExowalkError, match="plant.timestep"):
        MujocoPlant(config_from_dict({"plant": {"timestep": 0.0003}}))
    with pytest.raises(ExowalkError, match="plant.timestep"):
        substeps(0.001, 0.002)


def test_encoder_quantisation():
    cfg = config_from_dict({"plant": {"drive": {"quantize": True}}})
    plant = MujocoPlant(cfg, horizon=1.0)
    plant.reset(np.full(6, 0.1234567))
    c = cfg.plant.drive.encoder_counts * cfg.plant.drive.ratio / (2 * np.pi)
    assert np.allclose(plant.q * c, np.round(plant.q * c), atol=1e-6)
    assert np.abs(plant.q - plant.q_true).max() <= 0.5 / c + 1e-15
    q_prev = plant.q.copy()
    plant.apply(np.zeros(6))
    plant.advance()
    assert np.allclose(plant.dq, (plant.q - q_prev) / plant.period)


def test_disturbance_pushes_the_plant_as_in_eq14():
    """M q'' = tau - D - D_d - bias: with tau = bias + D + D_d the plant does not accelerate."""
    cfg = config_from_dict({"plant": {"drive": {"viscous": [0.0] * 6, "coulomb": [0.0] * 6,
                                                "torque_limit": [1000.0] * 6}, "limits": {"enabled": False}}})
    plant = MujocoPlant(cfg, horizon=2.0, seed=3)
    pin = pinocchio_model(plant.pm.description)
    q0 = np.array([0.3, 0.5, -0.2, 0.4, 0.1, -0.1])
    plant.reset(q0)
    for _ in range(200):
        plant.apply(gravity(pin, plant.q_true) + plant.disturbance())
        plant.advance()
    assert np.abs(plant.q_true - q0).max() < 1e-5

_PLANT = None


def _shared_plant():
    global _PLANT
    if _PLANT is None:
        cfg = config_from_dict({"plant": {"drive": {"torque_limit": [5.0, 60.0, 0.5, 20.0, 1e-3, 100.0]}}})
        _PLANT = MujocoPlant(cfg, horizon=1.0)
        _PLANT.reset(np.zeros(6))
    return _PLANT


@given(arrays(np.float64, 6, elements=st.floats(-1e6, 1e6)))
@settings(max_examples=200, deadline=None)
def test_apply_is_clip_and_counts_clipped_joints(tau):
    plant = _shared_plant()
    before = plant.saturated_ticks.copy()
    out = plant.apply(tau)
    lim = plant.torque_limit
    assert np.array_equal(out, np.clip(tau, -lim, lim))
    assert np.array_equal(plant.saturated_ticks - before, (np.abs(tau) > lim).astype(int))
