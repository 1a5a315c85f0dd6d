"""The 1 kHz closed loop: PD law on the logged state, determinism per seed, logs, errors."""

import json

import numpy as np
import pandas as pd
import pytest

from exowalk.analysis.metrics import cycle_windows, mae_deg, of_log, rmse_deg, tracking_metrics
from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.control.pd import PDController
from exowalk.errors import ExowalkError
from exowalk.joints import JOINTS
from exowalk.planning.trajectory import JointTrajectory, Reference
from exowalk.sim.loop import reference_table, simulate
from exowalk.studies.simulation import write_walk as write_log


def synthetic(T=2.0, dt=0.001, cycles=2, start=0.5):
    """A smooth periodic gait-like reference (q_d(t + T) = q_d(t) for t >= start)."""
    n = int(round((start + cycles * T) / dt)) + 1
    t = np.arange(n) * dt
    w = 2 * np.pi / T
    amp = np.array([0.3, 0.5, 0.3, 0.5, 0.05, 0.05])
    off = np.array([0.1, 0.4, 0.1, 0.4, 0.0, 0.0])
    ph = np.array([0, 1.0, np.pi, np.pi + 1.0, 0.5, 0.5 + np.pi])
    arg = w * t[:, None] + ph
    return JointTrajectory(dt=dt, q=off + amp * np.sin(arg), dq=amp * w * np.cos(arg),
                           ddq=-amp * w * w * np.sin(arg), period=T, periodic_start=start)


TRAJ = synthetic()


def test_pd_torque_is_the_pd_law_on_the_logged_state():
    cfg = ExowalkConfig()
    log = simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=1.5)
    kp, kd = np.array(cfg.control.pd.K_cp), np.array(cfg.control.pd.K_cd)
    expect = -kp * (log.q - log.qd) - kd * (log.dq - log.dqd)
    assert np.allclose(log.tau_cmd, expect, rtol=1e-12, atol=1e-12)
    lim = log.torque_limit
    assert np.array_equal(log.tau, np.clip(log.tau_cmd, -lim, lim))
    assert np.array_equal(log.saturated_ticks, (np.abs(log.tau_cmd) > lim).sum(axis=0))
    # starts at q_d(0) at rest, tracks (loosely: the paper's PD is weak against gravity)
    assert np.allclose(log.q[0], TRAJ.q[0]) and np.all(log.dq[0] == 0)
    assert np.all(np.isfinite(log.q)) and np.abs(log.q - log.qd).max() < 0.5


def test_saturation_counted_in_metrics(tmp_path):
    cfg = config_from_dict({"plant": {"drive": {"torque_limit": [2.0] * 6}}})
    log = simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.5)
    assert np.abs(log.tau).max() <= 2.0 and log.saturated_ticks.sum() > 0
    _, mpath = write_log(log, tmp_path)
    m = json.loads(mpath.read_text())
    assert m["saturated_ticks"] == int(log.saturated_ticks.sum())
    assert m["joints"]["lhp"]["saturated_ticks"] == int(log.saturated_ticks[0])


def test_same_seed_bit_identical_other_seed_differs():
    cfg = ExowalkConfig()
    a = simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.6, seed=11)
    b = simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.6, seed=11)
    c = simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.6, seed=12)
    for name in ("q", "dq", "tau", "dist_nonperiodic"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert not np.allclose(a.dist_nonperiodic, c.dist_nonperiodic)
    assert np.array_equal(a.dist_periodic, c.dist_periodic)
    assert not np.array_equal(a.q, c.q)


class _Bad:
    def __init__(self, out, at=3):
        self.name, self.out, self.at, self.k = "bad-ctrl", out, at, 0

    def reset(self):
        self.k = 0

    def step(self, t, q, dq, ref):
        self.k += 1
        return self.out if self.k > self.at else np.zeros(6)

    def signals(self):
        return {}


@pytest.mark.parametrize("out,msg", [(np.array([0, 0, 0, np.nan, 0, 0.0]), "not finite"),
                                     (np.zeros(4), "shape"), (None, "shape")])
def test_bad_controller_output_names_the_controller(out, msg):
    with pytest.raises(ExowalkError, match=rf"controller 'bad-ctrl'.*{msg}.*t = 0\.003"):
        simulate(ExowalkConfig(), _Bad(out), TRAJ, duration=0.1)


def test_non_dividing_timestep():
    cfg = config_from_dict({"plant": {"timestep": 0.0007}})
    with pytest.raises(ExowalkError, match="plant.timestep"):
        simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.1)


class _WithSignals(PDController):
    name = "pd-sig"

    def __init__(self, cfg):
        super().__init__(cfg)
        self._phi = np.zeros(6)
        self._g = np.zeros(1)

    def step(self, t, q, dq, ref):
        tau = super().step(t, q, dq, ref)
        self._phi[:] = 0.01 * tau
        self._g[0] = t
        return tau

    def signals(self):
        return {"phi": self._phi, "gain": self._g}


def test_log_files_and_signal_columns(tmp_path):
    cfg = ExowalkConfig()
    log = simulate(cfg, _WithSignals(cfg.control.pd), TRAJ, duration=0.4)
    csv, mpath = write_log(log, tmp_path)
    df = pd.read_csv(csv)
    for p in ("q", "dq", "qd", "dqd", "tau", "tau_cmd", "dist", "distd", "phi"):
        for j in JOINTS:
            assert f"{p}_{j}" in df.columns
    assert "gain" in df.columns and len(df) == 400
    assert np.allclose(df["phi_lhp"], 0.01 * log.tau_cmd[:, 0], rtol=1e-8, atol=1e-12)
    assert np.allclose(df["gain"], log.t)
    assert np.allclose(df[[f"tau_{j}" for j in JOINTS]].to_numpy(), log.tau, rtol=1e-9, atol=1e-12)
    m = json.loads(mpath.read_text())
    assert m["controller"] == "pd-sig"
    for j in JOINTS:
        assert m["joints"][j]["mae_deg"] >= 0 and m["joints"][j]["rmse_deg"] >= m["joints"][j]["mae_deg"]


def test_reference_table_equals_sample_into():
    tr = TRAJ
    for times in (np.arange(0, 9000) * 1e-3, np.linspace(0.0, 11.3, 777)):
        q, dq, ddq = reference_table(tr, times)
        ref = Reference()
        for k in range(0, len(times), 37):
            tr.sample_into(float(times[k]), ref)
            assert np.array_equal(q[k], ref.q) and np.array_equal(dq[k], ref.dq)
            assert np.array_equal(ddq[k], ref.ddq)


def test_metrics_closed_forms():
    t = np.arange(0, 6.0, 0.001)
    qd = np.zeros((len(t), 6))
    e = np.deg2rad(np.column_stack([np.full_like(t, 2.0), np.sin(2 * np.pi * t)] + [np.zeros_like(t)] * 4))
    m = tracking_metrics(t, qd + e, qd, JOINTS, period=2.0, periodic_start=1.0)
    assert m["lhp"]["mae_deg"] == pytest.approx(2.0) and m["lhp"]["rmse_deg"] == pytest.approx(2.0)
    assert m["lkp"]["mae_deg"] == pytest.approx(2 / np.pi, rel=1e-4)
    assert m["lkp"]["rmse_deg"] == pytest.approx(1 / np.sqrt(2), rel=1e-4)
    assert m["lkp"]["per_cycle"]["t_start"] == [1.0, 3.0]  # [5, 7) is not whole
    assert m["lkp"]["per_cycle"]["rmse_deg"][0] == pytest.approx(1 / np.sqrt(2), rel=1e-4)
    assert [w[1] - w[0] for w in cycle_windows(t, 2.0, 1.0)] == [2000, 2000]
    assert mae_deg(np.array([[-np.pi]]))[0] == pytest.approx(180.0)
    assert rmse_deg(np.array([[3.0], [-4.0]]) * np.pi / 180)[0] == pytest.approx(np.sqrt(12.5))


def test_tracking_figures(tmp_path):
    from exowalk.analysis.figures_tracking import tracking_sections

    cfg = ExowalkConfig()
    write_log(simulate(cfg, PDController(cfg.control.pd), TRAJ, duration=0.3), tmp_path)
    secs = tracking_sections(tmp_path, "pd")
    names = [f.path for s in secs for f in s.figures]
    assert names == ["fig7_pd.png", "fig8_pd.png", "fig9_pd.png", "fig10_pd.png"]
    for n in names:
        assert (tmp_path / n).stat().st_size > 1000


class _ClampingController:
    """Asks for exactly the drive limit on lhp (as a controller that clamps itself would)."""

    name = "clamp"

    def __init__(self, limit):
        self._tau = np.zeros(6)
        self._limit = limit

    def reset(self):
        pass

    def step(self, t, q, dq, ref):
        self._tau[:] = 0.0
        self._tau[0] = self._limit
        return self._tau

    def signals(self):
        return {}


def test_torque_at_the_limit_is_counted_even_when_the_controller_clamped_it():
    cfg = config_from_dict({"plant": {"drive": {"torque_limit": [3.0] * 6}}})
    log = simulate(cfg, _ClampingController(3.0), TRAJ, duration=0.2)
    m = of_log(log)
    assert m["joints"]["lhp"]["saturated_ticks"] == 0  # the plant never had to clip
    assert m["joints"]["lhp"]["at_limit_ticks"] == len(log.t)
    assert m["joints"]["lkp"]["at_limit_ticks"] == 0 and m["at_limit_ticks"] == len(log.t)
