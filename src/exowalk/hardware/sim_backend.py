"""The ``sim`` backend: the MuJoCo plant (``exowalk.sim.plant.MujocoPlant``) behind the joint bus.

Each ``write(tau)`` applies the torque (the plant saturates it at the drive limit) and
advances the plant by one controller period; since the loop runs on wall-clock time, the
plant runs in real time. ``read`` returns the plant's measured state (encoder-quantised if
``plant.drive.quantize``). The plant's period is ``1 / control.rate_hz``; it must equal
``hardware.period``. A skipped loop tick is not simulated: the plant then lags wall time by
that tick (the loop counts them as ``skipped_ticks``). Because the plant pauses with the loop
(``pauses_with_loop``), ``hardware.timing_clock = "auto"`` judges the loop watchdog and the
overrun rules on the plant's clock here (see :mod:`~exowalk.hardware.loop`).

The plant's periodic disturbance D(t) is the gait's (the wearer's periodic interaction torque):
``set_gait_weight(w)`` weights it, and the loop sets it each cycle from the session
(:meth:`~exowalk.hardware.session.Session.gait_weight`: 1 walking, fading out over the stopping
step, 0 standing, fading in again over the start of a walk) and reads it at the session's plan
time (D follows the gait's phase at any speed and after a restart); the non-periodic D_d stays
(docs/interpretation.md). ``open`` steps the plant once on each path (full and weighted D),
so that MuJoCo's first step and every compiled kernel of a tick are paid before the loop.
"""

from __future__ import annotations

import numpy as np

from exowalk.config import ExowalkConfig
from exowalk.errors import ExowalkError
from exowalk.hardware.bus import JointState
from exowalk.joints import N_JOINTS


class SimBus:
    name = "sim"
    pauses_with_loop = True  # the plant advances only on write: a stall of the loop is a stall of the plant

    def __init__(self, cfg: ExowalkConfig, q0: np.ndarray | None = None, horizon: float | None = None):
        from exowalk.sim.plant import MujocoPlant

        self.period = cfg.hardware.period
        if abs(1.0 / cfg.control.rate_hz - self.period) > 1e-12:
            raise ExowalkError(
                "hardware.period",
                f"{self.period:g} s must equal 1/control.rate_hz = {1.0 / cfg.control.rate_hz:g} s for the sim backend",
            )
        self.plant = MujocoPlant(cfg, horizon=horizon)
        self.q0 = np.zeros(N_JOINTS) if q0 is None else np.asarray(q0, dtype=np.float64)
        self.enabled = False
        self.quick_stopped = False
        self._zero = np.zeros(N_JOINTS)

    def open(self) -> None:
        # throwaway steps: MuJoCo's first mj_step takes milliseconds, and each kernel of a tick
        # compiles (or loads) on its first call: not in the loop's first cycles
        p = self.plant
        for w in (1.0, 0.5):
            p.reset(self.q0)
            p.gait_weight = w
            p.apply(self._zero)
            p.advance()
        p.gait_weight = 1.0
        p.reset(self.q0)

    def set_gait_weight(self, w: float, t_gait: float | None = None) -> None:
        """The weight of the plant's periodic disturbance D(t), in [0, 1], and the session's plan
        time ``t_gait`` [s] it is read at (module doc; None: the plant's own clock)."""
        if not 0.0 <= w <= 1.0:
            raise ExowalkError("gait weight", f"must be in [0, 1], got {w!r}")
        self.plant.gait_weight = float(w)
        if t_gait is not None and t_gait >= 0.0:
            self.plant.gait_tick = int(round(t_gait / self.period))

    def enable(self, timeout: float = 2.0) -> None:
        self.enabled = True
        self.quick_stopped = False

    def read(self, out: JointState) -> JointState:
        out.q[:] = self.plant.q
        out.dq[:] = self.plant.dq
        out.fresh[:] = True
        out.fault[:] = False
        out.alive[:] = True
        out.enabled[:] = self.enabled
        out.estop = False
        out.error_code[:] = 0
        return out

    def write(self, tau: np.ndarray) -> None:
        applied = self.plant.apply(tau if self.enabled and not self.quick_stopped else self._zero)
        self._tau = applied
        self.plant.advance()

    def quick_stop(self) -> None:
        self.quick_stopped = True

    def disable(self) -> None:
        self.enabled = False

    def close(self) -> None:
        self.enabled = False
