"""The adaptive repetitive controller: its equations against a plain-numpy reference, the
bounds of the fully saturated law, safety on any input, replay, and the closed loop on a small
plant with a purely periodic disturbance (learning converges and beats PD)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from exowalk.config import config_from_dict
from exowalk.config.control import ARCConfig
from exowalk.control import Controller
from exowalk.control.arc import ARCController
from exowalk.control.pd import PDController
from exowalk.control.registry import make_controller, names
from exowalk.errors import ExowalkError
from exowalk.planning.trajectory import JointTrajectory, Reference

N = 6
DT = 0.001


def _centres(rng, l=256):
    return np.hstack([rng.normal(0, 0.3, (l, N)), rng.normal(0, 1.0, (l, N)), rng.normal(0, 3.0, (l, N))])


class NumpyARC:
    """Plain-numpy transcription of eqs. 18-22, 34, 35, 49, 50, 51-56 (no numba, no shared code)."""

    def __init__(self, cfg, period_ticks, centres, law="full", observer=True, rbf=True, lim=np.inf,
                 t_learn=0.0):
        self.c = cfg
        self.P = period_ticks
        self.C = centres
        self.law, self.obs, self.use_rbf, self.lim, self.t_learn = law, observer, rbf, lim, t_learn
        self.L, self.k, self.a, self.G = (np.array(x) for x in (cfg.Lambda, cfg.kappa, cfg.alpha, cfg.Gamma))
        self.Kd = np.array(cfg.K_d)
        self.beta = np.full((len(centres), N), cfg.beta0)
        self.hist = {}
        self.started = False

    @staticmethod
    def Md(q):
        q1, q2, q3, q4, q5, q6 = q
        return 0.001 * np.array([1 + .1 * np.sin(q2), 1 + .1 * np.cos(q1), 1 + .1 * np.sin(q4),
                                 .2 * (1 + .1 * np.cos(q3)), 1 + .1 * np.sin(q6), 1 + .1 * np.cos(q5)])

    def step(self, t, q, dq, r):
        c = self.c
        if not self.started:
            self.started, self.t0 = True, t
            self.dq_prev, self.acc, self.R = dq.copy(), np.zeros(N), -self.Kd * dq
        e, de = q - r.q, dq - r.dq
        z = self.L * e + de
        v = -r.ddq + self.L * de
        gam = DT / (1 / (2 * np.pi * c.ddq_cutoff_hz) + DT)
        acc = self.acc + gam * ((dq - self.dq_prev) / DT - self.acc)
        x = np.concatenate([r.q, dq, acc])
        w = np.exp(-((x - self.C) ** 2).sum(1) / (2 * c.variance))
        nn = self.beta.T @ w if self.use_rbf else np.zeros(N)
        tr = t - self.t0
        s = np.full(N, tr / (1 + abs(tr))) if c.s_signal == "time" else z / (1 + np.abs(z))
        k = int(np.floor((t - self.t_learn) / DT + 0.5))
        if self.law == "none" or t - self.t_learn < -0.5 * DT:
            phi, phiT = np.zeros(N), np.zeros(N)
        else:
            phiT = self.hist.get(k - self.P, np.zeros(N))
            R = self.G * self.a * s * z
            phi = np.clip(phiT + R, c.phi_min, c.phi_max) if self.law == "full" \
                else np.clip(phiT, c.phi_min, c.phi_max) + R
            self.hist[k] = phi
        tau2 = -phi * s
        q2 = self.R + self.Kd * dq if self.obs else np.zeros(N)
        tau = np.clip(-self.k / self.a * z - nn + tau2 - q2, -self.lim, self.lim)
        if self.use_rbf:
            self.beta = self.beta + DT * c.Phi * (self.a * np.outer(w, z) - c.rho * self.beta)
        if self.obs:
            Md = self.Md(q)
            eps = 1e-7  # dM_d/dt by a central difference along dq
            Mdd = (self.Md(q + eps * dq) - self.Md(q - eps * dq)) / (2 * eps)
            h = Md * v + 0.5 * Mdd * z
            self.R = self.R - DT * self.Kd / Md * (nn - h + tau + phi * s + q2)
        self.acc, self.dq_prev = acc, dq.copy()
        return tau, phi, q2


def _random_inputs(rng, steps):
    for i in range(steps):
        t = i * DT
        ph = 2 * np.pi * t / 0.05 + np.arange(N)
        r = Reference(q=0.3 * np.sin(ph), dq=0.3 * 40 * np.pi * np.cos(ph), ddq=-3 * np.sin(ph), t=t)
        q = r.q + rng.normal(0, 0.003, N)
        dq = r.dq + rng.normal(0, 0.05, N)
        yield t, q, dq, r


@pytest.mark.parametrize("law, observer, rbf, s_signal", [
    ("full", True, True, "time"), ("partial", True, True, "time"),
    ("full", False, True, "z"), ("none", False, True, "time"),
])
def test_numba_kernel_matches_numpy_reference(law, observer, rbf, s_signal):
    rng = np.random.default_rng(11)
    cfg = ARCConfig(s_signal=s_signal, rho=0.3)
    C = _centres(rng)
    period = 0.037  # 37 ticks: several periods of learning
    lim = np.array([5.0, 5.0, 5.0, 2.0, 5.0, 5.0])
    c = ARCController(cfg, dt=DT, period=period, t_learn=0.01, centres=C, law=law, observer=observer,
                      rbf=rbf, torque_limit=lim)
    ref = NumpyARC(cfg, 37, C, law, observer, rbf, lim, t_learn=0.01)
    for t, q, dq, r in _random_inputs(rng, 200):
        tau = c.step(t, q, dq, r)
        tau_np, phi_np, q2_np = ref.step(t, q, dq, r)
        assert np.allclose(tau, tau_np, rtol=1e-9, atol=1e-11)
        assert np.allclose(c.signals()["phi"], phi_np, rtol=1e-12, atol=1e-14)
        assert np.allclose(c.signals()["qhat2"], q2_np, rtol=1e-7, atol=1e-12)
    assert np.allclose(c.beta, ref.beta, rtol=1e-10, atol=1e-14)


big = st.floats(-1e4, 1e4)


@given(st.lists(arrays(np.float64, N, elements=big), min_size=5, max_size=60),
       st.integers(2, 9), st.sampled_from(["time", "z"]))
@settings(max_examples=60, deadline=None)
def test_fully_saturated_phi_never_leaves_bounds(errors, period_ticks, s_signal):
    cfg = ARCConfig(s_signal=s_signal)
    c = ARCController(cfg, dt=DT, period=period_ticks * DT, centres=np.zeros((4, 3 * N)),
                      observer=True)
    r = Reference()
    for i, e in enumerate(errors):
        c.step(i * DT, e, -e * 10.0, r)
        phi = c.signals()["phi"]
        assert np.all(phi >= -1.0) and np.all(phi <= 1.0)
        assert np.all(c.memory.buf >= -1.0) and np.all(c.memory.buf <= 1.0)
        assert np.all(np.abs(c.signals()["tau2"]) <= 1.0)


def test_partial_law_exceeds_bounds_only_by_the_unsaturated_term():
    cfg = ARCConfig(s_signal="z")
    c = ARCController(cfg, dt=DT, period=3 * DT, centres=np.zeros((2, 3 * N)), law="partial")
    r = Reference()
    q = np.full(N, 0.01)
    hist = []
    for i in range(12):
        c.step(i * DT, q, np.zeros(N), r)
        phi = c.signals()["phi"].copy()
        z = np.array(cfg.Lambda) * 0.01
        R = 2.2 * 0.1 * z / (1 + z) * z  # Gamma alpha s(z) z
        prev = np.clip(hist[i - 3], -1, 1) if i >= 3 else 0.0
        assert np.allclose(phi, prev + R, rtol=1e-13)  # eq. 35
        hist.append(phi)
    assert np.all(hist[-1] > 1.0)  # the unsaturated term leaves the bounds (Remark 4)


anyf = st.floats(allow_nan=True, allow_infinity=True)


@given(arrays(np.float64, N, elements=anyf), arrays(np.float64, N, elements=anyf), anyf)
@settings(max_examples=150, deadline=None)
def test_no_nan_torque_and_no_corrupted_state(q, dq, t):
    c = ARCController(ARCConfig(), dt=DT, period=4 * DT, centres=np.zeros((8, 3 * N)),
                      torque_limit=np.full(N, 60.0))
    r = Reference()
    for i in range(5):  # learn a little first
        c.step(i * DT, np.full(N, 0.01), np.zeros(N), r)
    tau = c.step(t, q, dq, r)
    assert np.isfinite(tau).all() and np.all(np.abs(tau) <= 60.0)
    bad = not (np.isfinite(q).all() and np.isfinite(dq).all() and np.isfinite(t))
    if bad:
        assert np.all(tau == 0.0) and c.signals()["input_fault"][0] == 1.0
    for a in (c.beta, c.memory.buf, c.observer_state, *c.signals().values()):
        assert np.isfinite(a).all()
    tau = c.step(6 * DT, np.full(N, 0.01), np.zeros(N), r)  # recovers on the next good tick
    assert np.isfinite(tau).all() and c.signals()["input_fault"][0] == 0.0


# -- a small plant with a purely periodic disturbance -----------------------------------------
T_TOY = 1.0
W = 2 * np.pi / T_TOY
PH = np.arange(N) * 0.7
J_TOY = 1.5e-3 * np.array([1, 1, 1, 0.2, 1, 1])  # true inertia 1.5x the nominal M_d scale
B_TOY, G_TOY = 0.01, 2.0


def _toy_trajectory():
    t = np.arange(int(2 * T_TOY / DT) + 1) * DT
    a = W * t[:, None] + PH
    return JointTrajectory(DT, 0.3 * np.sin(a), 0.3 * W * np.cos(a), -0.3 * W * W * np.sin(a), T_TOY, 0.0)


def _toy_f(t, q, dq, tau):
    D = 0.6 * np.sin(W * t + 0.3) + 0.3 * np.cos(2 * W * t)  # periodic D(t), period T
    return dq, (tau - B_TOY * dq - G_TOY * np.sin(q) - D) / J_TOY


def _toy_run(ctrl, cycles, log=None):
    """Decoupled rigid joints J q'' + b q' + G sin q + D(t) = tau, RK4 at 0.5 ms, ZOH torque."""
    tr = _toy_trajectory()
    ref = Reference()
    q, dq = tr.q[0].copy(), tr.dq[0].copy()
    h = DT / 2
    err = np.empty((int(cycles * T_TOY / DT), N))
    for k in range(err.shape[0]):
        t = k * DT
        tr.sample_into(t, ref)
        tau = ctrl.step(t, q, dq, ref).copy()
        if log is not None:
            log.append((t, q.copy(), dq.copy(), ref.q.copy(), ref.dq.copy(), ref.ddq.copy(), tau))
        err[k] = q - ref.q
        for _ in range(2):
            k1 = _toy_f(t, q, dq, tau)
            k2 = _toy_f(t + h / 2, q + h / 2 * k1[0], dq + h / 2 * k1[1], tau)
            k3 = _toy_f(t + h / 2, q + h / 2 * k2[0], dq + h / 2 * k2[1], tau)
            k4 = _toy_f(t + h, q + h * k3[0], dq + h * k3[1], tau)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq = dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += h
    e = err.reshape(cycles, -1, N)
    return np.sqrt((e ** 2).mean(axis=1))  # RMSE per cycle and joint [rad]


def _toy_arc(variant="arc"):
    from exowalk.config import config_from_dict

    # the paper's literal design (the toy plant is on the paper's inertia scale)
    return make_controller(variant, config_from_dict({"control": {"arc": {"design": "paper"}}}), _toy_trajectory())


def test_arc_learns_periodic_disturbance_and_beats_pd():
    """On the paper's scale (true inertia 1.5x M_d, so the nominal model is a fair one and the
    observer estimates a bounded Q2) the paper's `arc` learns. On the SI MuJoCo plant, whose
    inertia is ~1e3 M_d, the same code oscillates: see docs/interpretation.md."""
    cycles = 6
    pd = _toy_run(PDController(), cycles)
    arc = _toy_run(_toy_arc("arc"), cycles)
    per_cycle = arc.mean(axis=1)
    assert np.all(np.diff(per_cycle) < 0)  # falls every cycle
    assert per_cycle[-1] < 0.5 * per_cycle[0]
    assert np.all(arc[-1] < pd[-1])  # every joint, last cycle
    # without the repetitive term the error does not fall like this
    rbf = _toy_run(_toy_arc("rbf"), cycles).mean(axis=1)
    assert rbf[-1] > 2 * per_cycle[-1]


def test_same_torque_in_closed_loop_and_when_replayed_by_hand():
    log = []
    _toy_run(_toy_arc("arc"), 2, log)
    fresh = _toy_arc("arc")
    for t, q, dq, rq, rdq, rddq, tau in log:
        got = fresh.step(t, q, dq, Reference(q=rq, dq=rdq, ddq=rddq, t=t))
        assert np.array_equal(got, tau)


def test_reset_forgets_everything():
    a = _toy_arc("arc")
    log = []
    _toy_run(a, 1, log)
    a.reset()
    b = _toy_arc("arc")
    for t, q, dq, rq, rdq, rddq, _ in log[:1500]:
        r = Reference(q=rq, dq=rdq, ddq=rddq, t=t)
        assert np.array_equal(a.step(t, q, dq, r), b.step(t, q, dq, r))


# -- registry, config ---------------------------------------------------------------------------
def test_variants_registered_and_satisfy_protocol():
    assert {"pd", "arc", "arc-partial", "arc-noobserver", "rbf", "arc-rlc"} <= set(names())
    for name in ("arc", "arc-partial", "arc-noobserver", "rbf", "arc-rlc"):
        c = _toy_arc(name)
        assert isinstance(c, Controller) and c.name == name
        assert {"phi", "tau2", "qhat2", "beta_norm", "z", "vf", "input_fault"} <= set(c.signals())


def test_torque_limit_from_plant_drive():
    from exowalk.config import ExowalkConfig
    from exowalk.control.variants import plant_torque_limit

    cfg = ExowalkConfig()
    lim = plant_torque_limit(cfg)
    if lim is not None:
        assert lim.shape == (N,) and np.all(lim > 0)


@pytest.mark.parametrize("data, field", [
    ({"control": {"arc": {"Lambda": [1, 2, 3]}}}, "control.arc.Lambda"),
    ({"control": {"arc": {"Gamma": [1, 2, 3, 4, 5, 6, 7]}}}, "control.arc.Gamma"),
    ({"control": {"arc": {"kappa": [0.1, 0.1, 0.1, 0.1, 0.1, 0.0]}}}, "control.arc.kappa"),
    ({"control": {"arc": {"alpha": [0.1, 0.1, 0.1, 0.1, 0.1, -0.1]}}}, "control.arc.alpha"),
    ({"control": {"arc": {"K_d": [0.1, 0.1, 0.1, 0.1, 0.1, float("nan")]}}}, "control.arc.K_d"),
    ({"control": {"arc": {"rho": 0}}}, "control.arc.rho"),
    ({"control": {"arc": {"variance": -1}}}, "control.arc.variance"),
    ({"control": {"arc": {"phi_min": 1, "phi_max": -1}}}, "control.arc"),
    ({"control": {"arc": {"s_signal": "phase"}}}, "control.arc.s_signal"),
])
def test_bad_gains_name_the_field(data, field):
    with pytest.raises(ExowalkError) as e:
        config_from_dict(data)
    assert e.value.field == field


def test_period_not_whole_number_of_ticks_is_handled():
    c = ARCController(ARCConfig(), dt=DT, period=0.0105, centres=np.zeros((2, 3 * N)))
    assert c.memory.n_int == 10 and c.memory.frac == pytest.approx(0.5)
    with pytest.raises(ExowalkError):
        ARCController(ARCConfig(), dt=DT, period=0.0015, centres=np.zeros((2, 3 * N)))
    with pytest.raises(ExowalkError):
        ARCController(ARCConfig(), dt=DT, period=1.0, centres=np.zeros((2, 5)))


def test_observer_in_the_loop_integrates_feedback_and_h():
    """Substituting (56) into (54): without torque saturation the beta_hat^T w and phi_hat^T s
    terms cancel and dR_hat/dt = K_d M_d^-1 (alpha^-1 kappa z + h) — the identity behind the
    observer's integral action (docs/interpretation.md)."""
    rng = np.random.default_rng(5)
    cfg = ARCConfig()
    c = ARCController(cfg, dt=DT, period=0.02, centres=_centres(rng))
    L, ak = np.array(cfg.Lambda), np.array(cfg.kappa) / np.array(cfg.alpha)
    kd = np.array(cfg.K_d)
    for t, q, dq, r in _random_inputs(rng, 120):
        before = c.observer_state.copy()
        c.step(t, q, dq, r)
        if t == 0.0:
            continue
        md = NumpyARC.Md(q)
        eps = 1e-7
        mdd = (NumpyARC.Md(q + eps * dq) - NumpyARC.Md(q - eps * dq)) / (2 * eps)
        z = L * (q - r.q) + (dq - r.dq)
        h = md * (-r.ddq + L * (dq - r.dq)) + 0.5 * mdd * z
        assert np.allclose(c.observer_state - before, DT * kd / md * (ak * z + h), rtol=1e-7, atol=1e-12)
