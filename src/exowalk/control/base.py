"""The controller protocol: the same object runs in simulation and on hardware.

A controller is constructed from its config (the immutable *model*) and owns preallocated
state (the mutable *data*). The loop calls ``step`` once per tick with the measured state and
the reference, and applies the torque it returns. The returned array belongs to the
controller and is overwritten by the next call: copy it to keep it.

Controllers never import a simulator or any I/O.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from exowalk.reference import Reference


@runtime_checkable
class Controller(Protocol):
    name: str

    def reset(self) -> None:
        """Forget all learned and filtered state; the next step is the first."""

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        """Joint torques [N m] for the measured ``q``, ``dq`` at time ``t``."""

    def signals(self) -> dict[str, np.ndarray]:
        """Internal signals to log, by name (e.g. ``phi``, ``qhat2``), as arrays per joint."""


class StepInputs:
    """A controller's own copies of one tick's inputs (q, dq, q_d, dq_d, ddq_d), preallocated.

    Copying into them (no allocation) means a numba kernel always sees the same array type,
    whatever the caller passes: read-only rows of a ``JointTrajectory``, views, lists. numba
    compiles one specialisation per argument type, and a new one met inside the real-time loop
    (a read-only reference array, say) costs seconds to compile, or ~20 ms to load from the
    cache: a watchdog trip. With these buffers the warm-up call compiles the only one."""

    def __init__(self, n: int):
        self.q, self.dq, self.qd, self.dqd, self.ddqd = (np.zeros(n) for _ in range(5))

    def load(self, q, dq, ref) -> None:
        try:
            n = self.q.size  # a length-1 input would broadcast into every joint: refused
            if len(q) != n or len(dq) != n or len(ref.q) != n or len(ref.dq) != n or len(ref.ddq) != n:
                raise ValueError
            self.q[:] = q
            self.dq[:] = dq
            self.qd[:] = ref.q
            self.dqd[:] = ref.dq
            self.ddqd[:] = ref.ddq
        except (ValueError, TypeError):
            raise ValueError(f"q, dq and the reference must have {self.q.size} values each (one per joint)") from None
