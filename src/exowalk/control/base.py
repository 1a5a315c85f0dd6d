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
