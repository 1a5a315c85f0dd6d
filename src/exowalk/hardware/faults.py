"""Fault drills from the config (``[[hardware.sim_faults]]``): rehearse the safety case.

IEC 80601-2-78 asks a rehabilitation robot's maker to show that each single fault ends in a
safe state. A drill is one table::

    [[hardware.sim_faults]]
    kind = "drop_frames"   # see KINDS
    joint = "lkp"          # the drive it happens to
    at_s = 4.0             # on the bus's clock: the cycle round(at_s / period) after enable
    count = 1              # drop_frames: frames lost; encoder_glitch: samples glitched

On the ``sim`` and ``mock`` backends :class:`DrillBus` fakes the fault in the samples the loop
reads (and in the torque a faulted drive would deliver); on the simulated CAN drives
(``canopen`` on the ``virtual`` interface) it is injected into the drive, which then behaves
as a faulty drive on the wire (``SimDrive.inject``). The expected outcome of each kind, with
``M = max_stale_cycles`` (:func:`~exowalk.hardware.supervisor.stale_limit`) and ``H`` the
heartbeat timeout in cycles (``ceil(heartbeat_timeout_ms / period)``):

==================  =========================================  ==================  ==========
kind                what happens                                trip                within
==================  =========================================  ==================  ==========
drop_frames         ``count`` process-data frames never come    none (count <= M)   --
                                                                stale_feedback      M + 1 (exactly: the
                                                                                    (M+1)-th lost frame)
following_error     the drive faults, 0x8611                    drive_fault         2
over_current        the drive faults, 0x2310                    drive_fault         2
lost_heartbeat      the heartbeat stops, data still flow        drive_lost          H + 2
silent              the drive says nothing at all               stale_feedback      M + 2
estop_input         the drive's e-stop input (0x60FD bit 16)    estop               2
encoder_glitch      ``count`` samples read 10 jump limits off   encoder_jump        2
==================  =========================================  ==================  ==========

"Within" counts cycles from the first cycle that reads the fault (``at_s``); every trip then
holds the safe state (OFF, or DAMPING for the e-stop, then OFF after ``safe_damp_time``).
Each drill writes two lines into ``events.jsonl``: ``fault_drill`` when it starts (with its
expected outcome) and ``fault_drill_outcome`` (``got``, ``latency_cycles``, ``state``,
``ok``) once the trip came or the window passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.hardware.bus import JointState
from exowalk.joints import INDEX, N_JOINTS

KINDS = ("drop_frames", "following_error", "over_current", "lost_heartbeat", "silent", "estop_input",
         "encoder_glitch")
ERROR_CODES = {"following_error": 0x8611, "over_current": 0x2310}
GLITCH_JUMPS = 10.0  # an encoder glitch reads this many jump limits off


def heartbeat_cycles(hw) -> int:
    return int(math.ceil(hw.canopen.heartbeat_timeout_ms * 1e-3 / hw.period - 1e-9))


def expected(kind: str, count: int, hw, max_stale: int) -> tuple[str, int]:
    """(the trip a drill must give, the most cycles it may take; ``none`` and the window)."""
    if kind == "drop_frames":
        return ("none", count + max_stale + 2) if count <= max_stale else ("stale_feedback", max_stale + 1)
    if kind in ERROR_CODES:
        return "drive_fault", 2
    if kind == "lost_heartbeat":
        return "drive_lost", heartbeat_cycles(hw) + 2
    if kind == "silent":
        return "stale_feedback", max_stale + 2
    if kind == "estop_input":
        return "estop", 2
    if kind == "encoder_glitch":
        return "encoder_jump", 2
    raise ExowalkError("hardware.sim_faults", f"unknown kind {kind!r}; known: {', '.join(KINDS)}")


@dataclass
class Drill:
    kind: str
    joint: int
    at_s: float
    count: int
    start: int  # the bus cycle (writes since enable) whose read shows the fault first
    expect: str = ""
    within: int = 0
    started: bool = False  # the fault is in effect (the bus side)
    seen_at: int = -1  # the loop cycle that first read it
    done: bool = False


class DrillBus:
    """A JointBus with the config's fault drills applied (see the module docstring).

    Everything not overridden goes to the wrapped bus. ``judge`` is called by the loop once a
    cycle, after the supervisor, and writes the drills' events."""

    def __init__(self, bus, hw, faults):
        from exowalk.hardware.supervisor import stale_limit

        self.inner = bus
        self.name = bus.name
        self.period = bus.period
        self.hw = hw
        self.native = hasattr(bus, "inject_drill")
        self.max_stale = stale_limit(hw)
        self.drills = []
        for f in faults:
            d = Drill(f.kind, INDEX[f.joint], f.at_s, f.count, int(round(f.at_s / hw.period)))
            d.expect, d.within = expected(d.kind, d.count, hw, self.max_stale)
            self.drills.append(d)
        self._glitch = GLITCH_JUMPS * hw.safety.jump_limit
        self._writes = -1  # before enable
        self._held = JointState()
        self._have_held = False
        self._dead = np.zeros(N_JOINTS, dtype=bool)  # drives that deliver no torque (faulted, silent)
        self._tau = np.zeros(N_JOINTS)

    def __getattr__(self, name):
        return getattr(self.inner, name)

    # -- JointBus -------------------------------------------------------------------------------
    def open(self) -> None:
        self.inner.open()

    def enable(self, timeout: float = 2.0) -> None:
        self.inner.enable(timeout)
        self._writes = 0
        self._arm_native(0)

    def read(self, out: JointState) -> JointState:
        self.inner.read(out)
        k = self._writes
        if k < 0:
            return out
        for d in self.drills:
            if k >= d.start and not d.started:
                d.started = True
            if not self.native and d.started:
                self._fake(d, k - d.start, out)
        if not self.native:  # what a fresh read leaves for the next held sample
            for j in range(N_JOINTS):
                if out.fresh[j]:
                    self._held.q[j], self._held.dq[j], self._held.tau[j] = out.q[j], out.dq[j], out.tau[j]
            self._have_held = True
        return out

    def write(self, tau: np.ndarray) -> None:
        if self._writes >= 0:
            self._arm_native(self._writes + 1)
            self._writes += 1
        if self._dead.any():
            np.copyto(self._tau, tau)
            self._tau[self._dead] = 0.0
            tau = self._tau
        self.inner.write(tau)

    def quick_stop(self) -> None:
        self.inner.quick_stop()

    def disable(self) -> None:
        self.inner.disable()

    def close(self) -> None:
        self.inner.close()

    # -- the faults -----------------------------------------------------------------------------
    def _arm_native(self, cycle: int) -> None:
        """On a bus that injects into its drives: inject before the exchange whose answer is
        read in ``cycle``."""
        if not self.native:
            return
        for d in self.drills:
            if d.start == cycle or (cycle == 0 and d.start < 0):
                self.inner.inject_drill(d.kind, d.joint, d.count, self._glitch)

    def _fake(self, d: Drill, i: int, out: JointState) -> None:
        """The fault ``i`` cycles after its start, in the samples (sim and mock backends)."""
        j = d.joint
        hold = False
        if d.kind == "drop_frames":
            hold = i < d.count
        elif d.kind in ERROR_CODES:
            out.fault[j] = True
            out.enabled[j] = False
            out.error_code[j] = ERROR_CODES[d.kind]
            self._dead[j] = True
        elif d.kind == "lost_heartbeat":
            out.alive[j] = i < heartbeat_cycles(self.hw)
        elif d.kind == "silent":
            hold = True
            out.alive[j] = i < heartbeat_cycles(self.hw)
            self._dead[j] = True
        elif d.kind == "estop_input":
            out.estop = True
        elif d.kind == "encoder_glitch":
            if i < d.count:
                out.q[j] += self._glitch
        if hold and self._have_held:
            out.q[j], out.dq[j], out.tau[j] = self._held.q[j], self._held.dq[j], self._held.tau[j]
            out.fresh[j] = False
        elif hold:
            out.fresh[j] = False

    # -- outcomes -------------------------------------------------------------------------------
    def judge(self, k: int, t: float, sup, emit) -> None:
        """Write each drill's start and outcome through ``emit(dict)`` (the loop's event log)."""
        from exowalk.hardware.supervisor import SafetyState, Trip

        for d in self.drills:
            if d.done or not d.started:
                continue
            base = {"kind": d.kind, "joint": _name(d.joint), "at_s": d.at_s, "count": d.count}
            if d.seen_at < 0:
                d.seen_at = k
                if sup.trip != Trip.NONE and sup.trip_t < t:
                    d.done = True
                    emit({"event": "fault_drill_outcome", **base, "cycle": k, "t": t, "got": "not run",
                          "detail": f"the supervisor had already tripped ({sup.trip.name.lower()})",
                          "ok": False})
                    continue
                emit({"event": "fault_drill", **base, "cycle": k, "t": t, "expected": d.expect,
                      "within_cycles": d.within})
            latency = k - d.seen_at + 1  # the drill's first cycle counts as 1
            tripped = sup.trip != Trip.NONE
            # a late trip is still reported (not ok); "none" is judged over the window
            window = d.within if d.expect == "none" else 2 * d.within + 10
            if tripped or latency >= window:
                d.done = True
                got = sup.trip.name.lower() if tripped else "none"
                safe = sup.state != SafetyState.OK
                ok = got == d.expect and (latency <= d.within and safe if tripped else True)
                emit({"event": "fault_drill_outcome", **base, "cycle": k, "t": t, "expected": d.expect,
                      "within_cycles": d.within, "got": got, "latency_cycles": latency,
                      "state": sup.state.name.lower(), "ok": bool(ok)})

    @property
    def outcomes_pending(self) -> bool:
        return any(not d.done for d in self.drills)


def _name(j: int) -> str:
    from exowalk.joints import JOINTS

    return JOINTS[j]


def with_drills(bus, hw):
    """``bus`` wrapped in a :class:`DrillBus` when the config has drills; refuses them on a bus
    with real drives."""
    if not hw.sim_faults:
        return bus
    if bus.name in ("canopen", "ethercat") and not hasattr(bus, "inject_drill"):
        raise ExowalkError("hardware.sim_faults", "fault drills run on the sim and mock backends and on "
                                                  f"simulated CAN drives, not on {bus.name}")
    if bus.name == "canopen" and getattr(bus, "sim", None) is None:
        raise ExowalkError("hardware.sim_faults", "fault drills need simulated drives "
                                                  "(hardware.canopen.interface = 'virtual', simulate_drives)")
    return DrillBus(bus, hw, hw.sim_faults)
