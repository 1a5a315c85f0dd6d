"""Standing held by the model's law (control/standing.py): the gains are the stated rule, the
gravity is the model's, the blend has no step, and after a stop the legs are still within a
second whatever controller walked (the loop on a virtual clock, the mock and sim backends)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig
from exowalk.control.registry import make_controller
from exowalk.control.standing import (
    BLEND_S,
    SETTLE_FACTOR,
    SETTLE_S,
    ZETA,
    StandingHold,
    for_bus,
    hold_gains,
    mock_hold,
    noise_omega,
    settle_omega,
    standing_hold,
)
from exowalk.errors import ExowalkError
from exowalk.hardware.backends import open_backend
from exowalk.hardware.bus import MockBus
from exowalk.hardware.log import read_log
from exowalk.hardware.loop import RealtimeLoop
from exowalk.hardware.realtime import VirtualClock
from exowalk.hardware.session import STANDING
from exowalk.joints import N_JOINTS, columns
from exowalk.planning import plan_gait
from exowalk.planning.stopping import JointStop, StopTable

STILL = 0.05  # [rad/s] the target: every joint slower than this from 1 s after entering standing
finite = st.floats(-2.0, 2.0, allow_nan=False)


@pytest.fixture(scope="module")
def model():
    cfg = ExowalkConfig()
    return cfg, standing_hold(cfg)


@pytest.fixture(scope="module")
def planned():
    cfg = ExowalkConfig()
    plan = plan_gait(cfg)
    return cfg, plan, StopTable(plan, cfg, plan.trajectory)


# -- the rule ---------------------------------------------------------------------------------------
@given(m=st.floats(0.01, 20.0), omega=st.floats(0.1, 40.0), zeta=st.floats(0.3, 2.0), b=st.floats(0.0, 5.0))
def test_the_gains_are_the_rule(m, omega, zeta, b):
    K, D = hold_gains(np.array([m]), omega, zeta, b)
    assert K[0] == pytest.approx(m * omega ** 2, rel=1e-12)
    assert D[0] == pytest.approx(max(2 * zeta * m * omega - b, 0.0), rel=1e-12, abs=1e-12)
    # the closed loop m e'' + (D + b) e' + K e = 0 has omega and zeta (wherever D is not clipped at 0)
    if D[0] > 0:
        assert math.sqrt(K[0] / m) == pytest.approx(omega, rel=1e-12)
        assert (D[0] + b) / (2 * math.sqrt(K[0] * m)) == pytest.approx(zeta, rel=1e-9)


def test_the_settling_rule_is_the_two_percent_time_of_critical_damping():
    x = SETTLE_FACTOR
    assert (1 + x) * math.exp(-x) == pytest.approx(0.02, rel=1e-4)
    assert settle_omega(SETTLE_S) * SETTLE_S == pytest.approx(x)


def test_the_model_law_takes_the_smallest_omega_of_its_rules(model):
    cfg, h = model
    from exowalk.model.nominal import nominal_model

    nm = nominal_model(cfg)
    dt = 1.0 / cfg.control.rate_hz
    sigma_v = nm.q_resolution / (dt * math.sqrt(6.0))
    m = nm.mass_diag(np.zeros(N_JOINTS))
    want = min(SETTLE_FACTOR / SETTLE_S, float(np.min(cfg.control.arc.model.noise_share * nm.torque_limit
                                                        / (2 * ZETA * m * sigma_v))))
    assert h.omega == pytest.approx(want, rel=1e-12)
    assert h.rule.omega_noise == pytest.approx(noise_omega(m, nm.torque_limit, sigma_v,
                                                           cfg.control.arc.model.noise_share))
    # at that omega the damping torque of the velocity noise is within the share on every joint
    _, D = hold_gains(m, h.omega, ZETA)
    assert np.all(D * sigma_v <= cfg.control.arc.model.noise_share * nm.torque_limit * (1 + 1e-12))
    assert h.omega * dt <= 0.05


def test_the_model_gravity_and_inertia_are_pinocchios(model):
    cfg, h = model
    from exowalk.model.nominal import nominal_model
    from exowalk.model.urdf import gravity, mass_matrix

    pm = nominal_model(cfg).pin
    rng = np.random.default_rng(3)
    for q in rng.uniform(-1.5, 1.5, size=(20, N_JOINTS)):
        np.testing.assert_allclose(h.gravity(q), gravity(pm, q), atol=1e-8)
        np.testing.assert_allclose(h.mass(q), np.diag(mass_matrix(pm, q)), rtol=1e-8)


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_the_coupled_modes_have_the_stated_damping(data):
    """One omega, D = (2 zeta / omega) K, K = omega^2 diag(M): each mode of M e'' + D e' + K e = 0
    has the damping ratio zeta sqrt(lambda), lambda the eigenvalues of M^-1 diag(M)."""
    n = data.draw(st.integers(2, 4))
    A = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=n * n, max_size=n * n))).reshape(n, n)
    M = A @ A.T + 0.2 * np.eye(n)
    omega = data.draw(st.floats(1.0, 30.0))
    zeta = data.draw(st.floats(0.3, 2.0))
    dm = np.diag(np.diag(M))
    K, D = omega ** 2 * dm, 2 * zeta * omega * dm
    Mi = np.linalg.inv(M)
    S = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ D]])
    lam = np.linalg.eigvals(Mi @ dm).real
    assert np.all(lam > 0)
    # the characteristic polynomial is the product of the modes' s^2 + 2 zeta omega lam s + omega^2 lam:
    # natural frequency omega sqrt(lam), damping ratio zeta sqrt(lam)
    want = np.array([1.0])
    for x in lam:
        want = np.polymul(want, [1.0, 2 * zeta * omega * x, omega ** 2 * x])
    got = np.poly(S).real
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7 * np.abs(want).max())


def test_too_fast_a_hold_for_the_loop_is_refused():
    with pytest.raises(ExowalkError, match="standing.omega"):
        StandingHold(md_desc=np.full((6, 3), -1), md_coef=np.ones((6, 125)), chain=np.zeros((0, 4)),
                     coef=np.zeros((0, 81)), viscous=0.0, torque_limit=10.0, omega=100.0, period=0.001)


# -- the blend --------------------------------------------------------------------------------------
def _mock_law():
    bus = MockBus(0.001, q0=np.zeros(N_JOINTS), inertia=0.3, damping=0.2, stiffness=4.0)
    bus.q_rest[:] = 0.1
    return bus, mock_hold(bus)


@settings(deadline=None)  # the first example may compile the kernel (a cold numba cache)
@given(q_hold=st.lists(finite, min_size=6, max_size=6), q=st.lists(finite, min_size=6, max_size=6),
       dq=st.lists(finite, min_size=6, max_size=6), tau=st.lists(finite, min_size=6, max_size=6))
def test_the_mock_law_is_the_closed_form(q_hold, q, dq, tau):
    bus, h = _mock_law()
    q_hold, q, dq, tau0 = (np.array(x) for x in (q_hold, q, dq, tau))
    K, D = bus.J * h.omega ** 2, 2 * ZETA * bus.J * h.omega - bus.b
    law = bus.k * (q_hold - bus.q_rest) + K * (q_hold - q) - D * dq  # G of the mock: its spring
    np.testing.assert_allclose(h.law(q_hold, q, dq), law, rtol=1e-12, atol=1e-12)
    n = int(math.ceil(BLEND_S / 0.001)) + 1
    ws = []
    for _ in range(n):
        tau = tau0.copy()
        assert h.step(True, q_hold, q, dq, tau)
        ws.append(h.weight)
        np.testing.assert_allclose(tau, (1 - h.weight) * tau0 + h.weight * law, rtol=1e-12, atol=1e-9)
    assert ws[-1] == 1.0 and np.all(np.diff(ws) >= 0)
    # no step: the weight moves at most the quintic's peak slope (1.875) times one cycle's share
    assert np.max(np.diff([0.0] + ws)) <= 1.875 * 0.001 / BLEND_S + 1e-12
    for _ in range(n):  # and back when standing ends
        h.step(False, q_hold, q, dq, tau0.copy())
    assert h.weight == 0.0


def test_a_bad_measurement_gives_no_hold_torque_and_a_nan_command_stays_nan():
    _, h = _mock_law()
    q_hold = np.zeros(N_JOINTS)
    for _ in range(400):
        h.step(True, q_hold, q_hold, np.zeros(N_JOINTS), np.zeros(N_JOINTS))
    q = np.zeros(N_JOINTS)
    q[2] = np.nan
    tau = np.ones(N_JOINTS)
    assert not h.step(True, q_hold, q, np.zeros(N_JOINTS), tau)
    assert np.all(tau == 0.0)  # w = 1: the law's share, zero
    tau = np.full(N_JOINTS, np.nan)
    h.step(True, q_hold, q_hold, np.zeros(N_JOINTS), tau)
    assert np.isnan(tau).all()  # the supervisor's COMMAND_NAN still sees the controller's fault


def test_the_law_clips_at_the_drive_limit(model):
    _, h = model
    q_hold = np.zeros(N_JOINTS)
    tau = h.law(q_hold, q_hold + 0.5, np.zeros(N_JOINTS))
    np.testing.assert_allclose(np.abs(tau), h.torque_limit)


# -- the stop ends at rest ------------------------------------------------------------------------
def test_every_stopping_step_ends_at_rest(planned):
    _, _, table = planned
    for stop in table.step_stops + table.shift_stops:
        tr = stop.trajectory
        # the samples before the held pose: the planned rates themselves reach zero (not only
        # the last sample, which the planner sets to zero)
        assert np.abs(tr.dq[-3]).max() < 1e-6 and np.abs(tr.ddq[-3]).max() < 1e-4
        assert np.abs(tr.q[-3] - tr.q[-1]).max() < 1e-6


@given(q0=st.lists(finite, min_size=6, max_size=6), dq0=st.lists(st.floats(-2, 2), min_size=6, max_size=6),
       ddq0=st.lists(st.floats(-10, 10), min_size=6, max_size=6), q1=st.lists(finite, min_size=6, max_size=6))
@settings(max_examples=50, deadline=None)
def test_the_joint_stop_ends_at_rest(q0, dq0, ddq0, q1):
    from exowalk.reference import Reference

    js = JointStop(np.array(q0), np.array(dq0), np.array(ddq0), np.array(q1), np.full(6, 1.5))
    r = Reference()
    js.sample_into(js.T * (1 - 1e-9), r)  # just before the end the quintic's rates are zero
    scale = 1 + np.abs(np.array(q1) - q0).max() + np.abs(dq0).max() + np.abs(ddq0).max()
    assert np.abs(r.dq).max() < 1e-6 * scale and np.abs(r.ddq).max() < 1e-4 * scale
    np.testing.assert_allclose(r.q, q1, atol=1e-6 * scale)
    js.sample_into(js.T, r)
    assert (r.dq == 0).all() and (r.ddq == 0).all() and np.allclose(r.q, q1)


# -- in the loop ------------------------------------------------------------------------------------
def _session(tmp_path, backend, controller, cfg, planned, kick=0.0, standing="auto"):
    """Walk, a stop after the first step, hold 1.5 s, fade; ``kick`` [rad/s] added to every joint's
    speed 0.3 s into standing (the mock's joints). The log and the loop."""
    _, plan, stops = planned
    traj = plan.trajectory
    cfg.hardware.hold_time = 1.5
    bus = open_backend(backend, cfg, q0=np.zeros(N_JOINTS))
    if backend == "mock":
        bus.b = 0.0  # a joint the walking controller alone leaves lightly damped
    ctrl = make_controller(controller, cfg, traj)
    entered = []

    def hook(loop, k):
        if loop.session.motion == STANDING and not entered:
            entered.append(k)
        if kick and entered and k == entered[0] + 300:
            bus.dq += kick

    try:
        loop = RealtimeLoop(cfg.hardware, bus, ctrl, traj, tmp_path, duration=4.5, install_signals=False, hook=hook,
                            stops=stops, clock=VirtualClock(), standing=standing)
        res = loop.run()
    finally:
        bus.close()
    return res, read_log(tmp_path / "log.csv"), loop


def _still_after(d, after=1.0) -> float:
    stand = d[d.phase == "standing"]
    t = stand.t.to_numpy() - stand.t.iloc[0]
    return float(np.abs(stand[columns("dq")].to_numpy()[t >= after]).max())


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["pd", "arc"])
def test_the_sim_backend_stands_still_within_a_second_of_a_stop(tmp_path, planned, controller):
    cfg = ExowalkConfig()
    res, d, loop = _session(tmp_path, "sim", controller, cfg, planned)
    assert res.safety == "ok" and res.timing["stop"]["planner"] == "dcm"
    assert list(dict.fromkeys(d.phase))[-3:] == ["standing", "fade", "done"]
    assert _still_after(d) <= STILL
    assert loop.standing is not None and loop.standing.weight == 1.0
    # no torque step where the law takes over: the command moves per cycle no more than walking
    tc = d[columns("tau_cmd")].to_numpy()
    i0 = int(np.nonzero(d.phase.to_numpy() == "standing")[0][0])
    walk = np.abs(np.diff(tc[i0 - 2000:i0], axis=0)).max()
    assert np.abs(np.diff(tc[i0 - 1:i0 + 400], axis=0)).max() <= max(walk, 1.0)


@pytest.mark.slow
def test_without_the_law_pd_leaves_the_leg_swinging(tmp_path, planned):
    """The same stop with the law switched off (what the issue measured): PD alone is not still."""
    res, d, _ = _session(tmp_path, "sim", "pd", ExowalkConfig(), planned, standing=None)
    assert res.safety == "ok"
    assert _still_after(d) > STILL


@pytest.mark.parametrize("controller", ["pd", "arc"])
def test_the_mock_backend_is_still_within_a_second_after_a_kick_in_standing(tmp_path, planned, controller):
    cfg = ExowalkConfig()
    res, d, loop = _session(tmp_path, "mock", controller, cfg, planned, kick=1.0)
    assert res.safety == "ok", res.timing["events"]
    assert _still_after(d) <= STILL
    assert loop.standing.omega == pytest.approx(settle_omega())  # the mock's own joints: J, no gravity


def test_the_mock_without_the_law_is_not_still_after_the_kick(tmp_path, planned):
    res, d, _ = _session(tmp_path, "mock", "pd", ExowalkConfig(), planned, kick=1.0, standing=None)
    assert res.safety == "ok"
    assert _still_after(d) > STILL


def test_for_bus_picks_the_model(model):
    cfg, _ = model
    bus = MockBus(0.001, inertia=0.2, damping=1.0)
    h = for_bus(bus)
    assert h.mass(np.zeros(N_JOINTS)) == pytest.approx(np.full(N_JOINTS, 0.2))

    class RealDrives:
        name = "ethercat"
        period = 0.001

    assert for_bus(RealDrives()) is None  # no model known: the caller passes one (exowalk run does)
    assert for_bus(RealDrives(), cfg).omega == pytest.approx(standing_hold(cfg).omega)
