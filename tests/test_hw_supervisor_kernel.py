"""The supervisor's numba kernels against a plain-NumPy reference of the same checks.

:class:`ReferenceSupervisor` is the one other implementation of the supervisor's checks and
torque shaping (``exowalk.hardware.supervisor`` has only the kernels); it reads the same
layouts and keeps the same data, written the array way. The hypothesis test drives both with
the same random cycles and asserts that they agree; ``test_hw_supervisor.py`` runs each of its
tests against both."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config.hardware import HardwareConfig
from exowalk.hardware.bus import JointState
from exowalk.hardware.supervisor import (
    C_STALE,
    C_STUCK,
    F_ARMED,
    F_CHECK_TRACKING,
    F_ESTOP,
    F_OVERRUN_TRIP,
    JL_DAMPING,
    JL_E_MAX,
    JL_Q_MAX,
    JL_Q_MIN,
    JL_TAU_MAX,
    JL_V_MAX,
    L_B_WALL,
    L_GAP_MAX,
    L_JUMP,
    L_K_WALL,
    L_MAX_OVERRUNS,
    L_MAX_STALE,
    L_SAFE_TAU,
    L_STUCK_CYCLES,
    L_STUCK_SPEED,
    L_ZONE,
    SafetyState,
    Supervisor,
    Trip,
)
from exowalk.joints import N_JOINTS
from exowalk.planning.trajectory import Reference

P = 0.001
_BITS = 1 << np.arange(N_JOINTS)


class ReferenceSupervisor(Supervisor):
    """The supervisor with its two kernels replaced by NumPy code (the reference)."""

    def _fire(self, reason: Trip, joint: int, value: float, limit: float) -> None:
        self._fired |= 1 << int(reason)
        if self.who[0] == Trip.NONE:
            self.who[:] = (int(reason), joint)
            self.what[:] = (value, limit)

    def _checks(self, gap, meas, ref, tau_cmd):
        jl, lim, fl = self.joint_limits, self.limits, self.flags
        q, dq, fresh = meas.q, meas.dq, meas.fresh
        stale, stuck = self.counters[C_STALE], self.counters[C_STUCK]
        self._fired = 0
        self.who[:] = (Trip.NONE, -1)
        first = lambda mask: int(np.argmax(mask))  # noqa: E731
        if fl[F_ESTOP]:
            self._fire(Trip.ESTOP, -1, 1.0, 0.0)
        if gap > lim[L_GAP_MAX]:
            self._fire(Trip.LOOP_WATCHDOG, -1, gap, lim[L_GAP_MAX])
        if fl[F_OVERRUN_TRIP]:
            self._fire(Trip.OVERRUN, -1, float(self._consecutive_overruns), lim[L_MAX_OVERRUNS])
        if meas.fault.any():
            j = first(meas.fault)
            self._fire(Trip.DRIVE_FAULT, j, float(meas.error_code[j]), 0.0)
        elif fl[F_ARMED] and not meas.enabled.all():
            j = first(~meas.enabled)
            self._fire(Trip.DRIVE_FAULT, j, float(meas.error_code[j]), 0.0)
        if not meas.alive.all():
            self._fire(Trip.DRIVE_LOST, first(~meas.alive), 0.0, 0.0)
        stale[~fresh] += 1
        over = ~fresh & (stale > lim[L_MAX_STALE])
        if over.any():
            j = first(over)
            self._fire(Trip.STALE_FEEDBACK, j, float(stale[j]), lim[L_MAX_STALE])
        ok = np.isfinite(q) & np.isfinite(dq)
        finite = bool(ok.all())
        if not finite:
            j = first(~ok)
            self._fire(Trip.SENSOR_NAN, j, float(q[j]) if not np.isfinite(q[j]) else float(dq[j]), 0.0)
        else:
            d = np.abs(q - self.q_fresh)
            allowed = lim[L_JUMP] * np.maximum(stale + 1, meas.periods)
            jumped = fresh & (d > allowed)  # NaN before the first sample compares False
            if jumped.any():
                j = first(jumped)
                self._fire(Trip.ENCODER_JUMP, j, float(d[j]), float(allowed[j]))
            still = (d == 0.0) & (np.abs(ref.dq) > lim[L_STUCK_SPEED])
            stuck[fresh & still] += 1
            stuck[fresh & ~still] = 0  # a held (stale) sample is not a stuck encoder
            self.q_fresh[fresh] = q[fresh]
            if (stuck >= lim[L_STUCK_CYCLES]).any():
                j = first(stuck >= lim[L_STUCK_CYCLES])
                self._fire(Trip.ENCODER_STUCK, j, float(q[j]), lim[L_STUCK_CYCLES])
            for side, beyond in ((JL_Q_MIN, q < jl[JL_Q_MIN]), (JL_Q_MAX, q > jl[JL_Q_MAX])):
                if beyond.any():
                    j = first(beyond)
                    self._fire(Trip.POSITION_LIMIT, j, float(q[j]), float(jl[side, j]))
            fast = np.abs(dq) > jl[JL_V_MAX]
            if fast.any():
                j = first(fast)
                self._fire(Trip.VELOCITY_LIMIT, j, float(dq[j]), float(jl[JL_V_MAX, j]))
            if fl[F_CHECK_TRACKING]:
                e = q - ref.q
                off = np.abs(e) > jl[JL_E_MAX]
                if off.any():
                    j = first(off)
                    self._fire(Trip.TRACKING_ERROR, j, float(e[j]), float(jl[JL_E_MAX, j]))
        stale[fresh] = 0
        if not np.isfinite(tau_cmd).all():
            j = first(~np.isfinite(tau_cmd))
            self._fire(Trip.COMMAND_NAN, j, float(tau_cmd[j]), 0.0)
        return self._fired, finite

    def _output(self, q, dq, tau_cmd, finite):
        jl, lim, tau = self.joint_limits, self.limits, self._tau
        sat = soft = 0
        if self.state == SafetyState.OK:
            upper = np.maximum(q - (jl[JL_Q_MAX] - lim[L_ZONE]), 0.0)
            lower = np.maximum((jl[JL_Q_MIN] + lim[L_ZONE]) - q, 0.0)
            tau[:] = (tau_cmd - lim[L_K_WALL] * upper - lim[L_B_WALL] * np.maximum(dq, 0.0) * (upper > 0)
                      + lim[L_K_WALL] * lower - lim[L_B_WALL] * np.minimum(dq, 0.0) * (lower > 0))
            soft = int(np.dot((upper > 0) | (lower > 0), _BITS))
            clamped = np.abs(tau) > jl[JL_TAU_MAX]
            sat = int(np.dot(clamped, _BITS))
            np.clip(tau, -jl[JL_TAU_MAX], jl[JL_TAU_MAX], out=tau)
        elif self.state == SafetyState.DAMPING and finite:
            tau[:] = np.clip(-jl[JL_DAMPING] * dq, -lim[L_SAFE_TAU], lim[L_SAFE_TAU])
        else:
            tau[:] = 0.0
        if not np.isfinite(tau).all():
            tau[:] = 0.0
        return sat, soft


# -- the kernels agree with the reference on random states --------------------------------------
_val = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1.99, 2.01]))
_vec = st.lists(_val, min_size=N_JOINTS, max_size=N_JOINTS)
_bools = st.lists(st.booleans(), min_size=N_JOINTS, max_size=N_JOINTS)
_cycle = st.fixed_dictionaries({
    "q": _vec, "dq": _vec, "ref_q": _vec, "ref_dq": _vec, "tau": _vec,
    "fresh": _bools, "periods": st.lists(st.integers(1, 3), min_size=N_JOINTS, max_size=N_JOINTS),
    "fault": _bools, "alive": _bools, "enabled": _bools,
    "estop": st.booleans(), "overrun": st.booleans(), "gap": st.sampled_from([1.0, 1.0, 1.0, 30.0]),
    "settle": st.integers(0, 3), "nudge": st.sampled_from([0.0, 0.0, 0.015, 0.03]),
})


@settings(max_examples=150, deadline=None)
@given(st.lists(_cycle, min_size=1, max_size=6), st.booleans())
def test_kernel_and_python_reference_agree(cycles, armed):
    cfg = HardwareConfig()
    cfg.safety.max_stale_cycles = 2
    cfg.safety.stuck_cycles = 2
    cfg.max_consecutive_overruns = 1
    a, b = Supervisor(cfg), ReferenceSupervisor(cfg)
    for s in (a, b):
        s.armed = armed
    start = 0.0
    for k, c in enumerate(cycles):
        for i in range(c["settle"] + 1):
            meas = JointState()
            meas.q[:] = np.array(c["q"]) + i * c["nudge"]  # repeated cycles: still, or moving
            meas.dq[:] = c["dq"]
            meas.fresh[:] = c["fresh"]
            meas.periods[:] = c["periods"]
            meas.fault[:] = c["fault"]
            meas.alive[:] = c["alive"]
            meas.enabled[:] = c["enabled"]
            meas.error_code[:] = 0x2310
            meas.estop = c["estop"]
            ref = Reference()
            ref.q[:] = np.nan_to_num(c["ref_q"])
            ref.dq[:] = np.nan_to_num(c["ref_dq"])
            tau = np.array(c["tau"]) * 30.0
            start += c["gap"] * P
            outs = [s.step(k, k * P, start, c["overrun"], meas, ref, tau).copy() for s in (a, b)]
            assert a.fired == b.fired
            assert (a.state, a.trip, a.trip_joint) == (b.state, b.trip, b.trip_joint)
            np.testing.assert_equal(a.trip_value, b.trip_value)
            np.testing.assert_equal(a.trip_limit, b.trip_limit)
            assert (a.sat_mask, a.soft_mask) == (b.sat_mask, b.soft_mask)
            np.testing.assert_array_equal(a.counters, b.counters)
            np.testing.assert_array_equal(a.q_fresh, b.q_fresh)
            np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12)
            assert np.isfinite(outs[0]).all()
    assert [e.reason for e in a.events] == [e.reason for e in b.events]


def test_the_layouts_bind_each_config_value_to_its_name():
    """Each row of the packed model is the config value of its name (a mix-up would swap two)."""
    cfg = HardwareConfig()
    cfg.safety.q_min = [-0.1 * (j + 1) for j in range(N_JOINTS)]
    cfg.safety.max_stale_cycles = 7
    sup = Supervisor(cfg)
    s = cfg.safety
    np.testing.assert_array_equal(sup.joint_limits[JL_Q_MIN], s.q_min)
    np.testing.assert_array_equal(sup.joint_limits[JL_Q_MAX], s.q_max)
    np.testing.assert_array_equal(sup.joint_limits[JL_V_MAX], s.velocity_limit)
    np.testing.assert_array_equal(sup.joint_limits[JL_E_MAX], s.tracking_error_limit)
    np.testing.assert_array_equal(sup.joint_limits[JL_TAU_MAX], s.torque_limit)
    np.testing.assert_array_equal(sup.joint_limits[JL_DAMPING], s.safe_damping)
    expect = {L_GAP_MAX: s.watchdog_periods * cfg.period, L_MAX_OVERRUNS: cfg.max_consecutive_overruns,
              L_JUMP: s.jump_limit, L_STUCK_SPEED: s.stuck_speed, L_STUCK_CYCLES: s.stuck_cycles,
              L_MAX_STALE: 7, L_ZONE: s.soft_zone, L_K_WALL: s.soft_stiffness, L_B_WALL: s.soft_damping,
              L_SAFE_TAU: s.safe_torque}
    for row, value in expect.items():
        assert sup.limits[row] == value, row
    assert not sup.limits.flags.writeable and not sup.joint_limits.flags.writeable
