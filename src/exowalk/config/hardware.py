"""Real-time loop, joint-bus, drive and safety-supervisor parameters (``[hardware]``).

Lists of six values follow the joint order ``lhp, lkp, rhp, rkp, rhr, lhr``.

Drive defaults (the paper, Section IV, gives only 160:1 harmonic drives, 5000 r/min and
incremental encoders): a Maxon RE 40 (150 W) class DC motor with a 500-line encoder read in
quadrature (2000 counts per motor turn) and a 177 mN m rated torque. The CiA-402 target torque
(0x6071) is in per mille of the rated torque (0x6076). See docs/hardware.md.

Joint limits default to those of the MARCH IV exoskeleton (shared/reference-data.md): hip
flexion -21..99 deg, hip ab/adduction -18.5..16 deg, knee -5..112 deg.
"""

from __future__ import annotations

import math
import re
from typing import Literal

from pydantic import Field, PositiveFloat, PositiveInt, field_validator, model_validator

from exowalk.config.base import StrictModel, each
from exowalk.joints import N_JOINTS

_D = math.pi / 180.0


def _six(name: str, v: list[float], positive: bool = True) -> list[float]:
    if len(v) != N_JOINTS:
        raise ValueError(f"{name} needs {N_JOINTS} values (one per joint), got {len(v)}")
    out = [float(x) for x in v]
    if any(not math.isfinite(x) for x in out):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and any(x <= 0.0 for x in out):
        raise ValueError(f"{name} must be positive, got {v}")
    return out


class DriveConfig(StrictModel):
    """Scaling between drive units (counts, per mille of rated torque) and joint SI units."""

    gear_ratio: PositiveFloat = Field(160.0, le=1000.0, description="motor turns per joint turn (harmonic drive)")
    counts_per_rev: PositiveInt = Field(2000, le=2**24, description="encoder counts per motor turn (quadrature)")
    rated_torque: PositiveFloat = Field(0.177, description="motor rated torque 0x6076 [N m]")
    efficiency: float = Field(
        0.8, gt=0.0, le=1.0, description="gear efficiency used in the torque scaling (as plant.drive.efficiency)"
    )
    velocity_unit: PositiveFloat = Field(
        1.0, description="counts/s per unit of 0x606C velocity actual value (Copley: 0.1)"
    )
    polarity: list[float] = Field(
        default_factory=lambda: [1.0] * N_JOINTS, description="+1/-1 per joint: drive sense vs joint sign"
    )
    zero_counts: list[float] = Field(
        default_factory=lambda: [0.0] * N_JOINTS,
        description="encoder count at joint angle 0, per joint (incremental encoders: from homing)",
        json_schema_extra=each(ge=-(2.0**31), le=2.0**31),
    )

    @field_validator("polarity")
    @classmethod
    def _pol(cls, v: list[float]) -> list[float]:
        v = _six("polarity", v, positive=False)
        if any(x not in (1.0, -1.0) for x in v):
            raise ValueError(f"polarity entries must be +1 or -1, got {v}")
        return v

    @field_validator("zero_counts")
    @classmethod
    def _zero(cls, v: list[float]) -> list[float]:
        return _six("zero_counts", v, positive=False)


class CanopenConfig(StrictModel):
    interface: str = Field("virtual", description="python-can interface (socketcan, pcan, virtual ...)")
    channel: str = Field("exowalk", description="python-can channel (can0 ...)")
    bitrate: PositiveInt = Field(1_000_000, description="CAN bit rate [bit/s]")
    node_ids: list[int] = Field(default_factory=lambda: [1, 2, 3, 4, 5, 6], description="node id per joint")
    heartbeat_ms: PositiveInt = Field(50, description="drive heartbeat period 0x1017 [ms]")
    heartbeat_timeout_ms: PositiveInt = Field(200, description="host declares a drive lost after [ms]")
    simulate_drives: bool = Field(
        True, description="on the 'virtual' interface, start simulated CiA-402 drives to answer"
    )

    @field_validator("node_ids")
    @classmethod
    def _ids(cls, v: list[int]) -> list[int]:
        if len(v) != N_JOINTS or len(set(v)) != N_JOINTS or any(not 1 <= x <= 127 for x in v):
            raise ValueError(f"node_ids needs {N_JOINTS} distinct ids in 1..127, got {v}")
        return v


class EthercatConfig(StrictModel):
    """The EtherCAT segment. The paper's (four Copley two-axis drives, eight joints, the hip yaws
    held at zero): ``axes_per_slave = 2``, ``slaves = [0, 0, 1, 1, 3, 2]``,
    ``axes = [0, 1, 0, 1, 0, 0]``, ``hold_axes = [[2, 1], [3, 1]]`` (see docs/hardware.md)."""

    ifname: str = Field("eth0", description="network interface the EtherCAT segment is on")
    slaves: list[int] = Field(
        default_factory=lambda: [0, 1, 2, 3, 4, 5], description="slave position (0-based) per joint",
        json_schema_extra=each(ge=0, le=65535),
    )
    axes_per_slave: int = Field(
        1, ge=1, le=4, description="axes per drive (Copley two-axis: 2); axis n's CiA-402 objects at +n*0x800"
    )
    axes: list[int] = Field(
        default_factory=lambda: [0] * N_JOINTS, description="axis (0 = A, 1 = B ...) of each joint on its slave"
    )
    hold_axes: list[list[int]] = Field(
        default_factory=list,
        description="[slave, axis] pairs the drives hold at zero position (cyclic synchronous position), "
        "e.g. the hip yaws",
    )

    @model_validator(mode="after")
    def _layout(self) -> "EthercatConfig":
        if len(self.slaves) != N_JOINTS or len(self.axes) != N_JOINTS:
            raise ValueError(f"slaves and axes need {N_JOINTS} values (one per joint)")
        if any(len(h) != 2 for h in self.hold_axes):
            raise ValueError("hold_axes entries are [slave, axis] pairs")
        pairs = list(zip(self.slaves, self.axes)) + [(h[0], h[1]) for h in self.hold_axes]
        for slave, axis in pairs:
            if not 0 <= slave <= 65535 or not 0 <= axis < self.axes_per_slave:
                raise ValueError(f"[slave, axis] = [{slave}, {axis}] is outside the segment "
                                 f"(axes 0..{self.axes_per_slave - 1} per slave)")
        if len(set(pairs)) != len(pairs):
            raise ValueError("each [slave, axis] may serve one joint or one held axis only")
        return self


class SafetyConfig(StrictModel):
    """Limits the supervisor enforces every cycle (see exowalk.hardware.supervisor)."""

    torque_limit: list[float] = Field(
        default_factory=lambda: [60.0] * N_JOINTS, description="per-joint torque clamp [N m]"
    )
    q_min: list[float] = Field(
        default_factory=lambda: [-21 * _D, -5 * _D, -21 * _D, -5 * _D, -18.5 * _D, -18.5 * _D],
        description="hard position limits, lower [rad] (trip beyond)",
    )
    q_max: list[float] = Field(
        default_factory=lambda: [99 * _D, 112 * _D, 99 * _D, 112 * _D, 16 * _D, 16 * _D],
        description="hard position limits, upper [rad] (trip beyond)",
    )
    soft_zone: PositiveFloat = Field(5 * _D, description="width of the damped zone inside each limit [rad]")
    soft_stiffness: float = Field(200.0, ge=0.0, description="wall stiffness inside the soft zone [N m/rad]")
    soft_damping: float = Field(5.0, ge=0.0, description="damping toward the limit in the soft zone [N m s/rad]")
    velocity_limit: list[float] = Field(
        default_factory=lambda: [3.0, 4.5, 3.0, 4.5, 2.0, 2.0],
        description="|dq| limit [rad/s]; the reference may use at most 90% of it "
        "(the default plan's knees reach 3.7 rad/s; 5000 r/min through 160:1 is 3.27 rad/s)",
    )
    tracking_error_limit: list[float] = Field(
        default_factory=lambda: [0.35] * N_JOINTS, description="|q - q_ref| limit [rad]"
    )
    jump_limit: PositiveFloat = Field(0.02, description="largest believable encoder step per cycle [rad]")
    stuck_cycles: PositiveInt = Field(
        250, description="cycles of an unchanged reading, while the reference moves, that mean a stuck encoder"
    )
    stuck_speed: PositiveFloat = Field(0.1, description="reference speed above which a joint must move [rad/s]")
    max_stale_cycles: PositiveInt | None = Field(
        None, le=10000, description="more stale samples in a row than this trip stale_feedback; default: the "
        "periods a joint at its velocity limit takes to cross soft_zone, at least 2 (19 at 1 ms, 4 at 4 ms)",
    )
    watchdog_periods: PositiveFloat = Field(
        20.0, description="a gap between cycle starts above this many periods trips"
    )
    safe_damping: list[float] = Field(
        default_factory=lambda: [5.0] * N_JOINTS, description="damping of the safe state [N m s/rad]"
    )
    safe_torque: PositiveFloat = Field(20.0, description="largest torque of the safe state [N m]")
    safe_damp_time: PositiveFloat = Field(0.5, description="damping time before the drives are switched off [s]")

    @field_validator("torque_limit", "velocity_limit", "tracking_error_limit", "safe_damping")
    @classmethod
    def _pos(cls, v: list[float], info) -> list[float]:
        return _six(info.field_name, v)

    @field_validator("q_min", "q_max")
    @classmethod
    def _lims(cls, v: list[float], info) -> list[float]:
        return _six(info.field_name, v, positive=False)

    @model_validator(mode="after")
    def _order(self) -> "SafetyConfig":
        for j in range(N_JOINTS):
            if not self.q_max[j] - self.q_min[j] > 2 * self.soft_zone:
                raise ValueError(
                    f"q_max - q_min must exceed 2*soft_zone for every joint (joint {j})"
                )
        return self


class SimFault(StrictModel):
    """One fault drill (``[[hardware.sim_faults]]``; exowalk.hardware.faults gives the outcomes)."""

    kind: Literal["drop_frames", "following_error", "over_current", "lost_heartbeat", "silent", "estop_input",
                  "encoder_glitch"] = Field(description="what goes wrong")
    joint: Literal["lhp", "lkp", "rhp", "rkp", "rhr", "lhr"] = Field(description="the joint whose drive it happens to")
    at_s: float = Field(ge=0.0, le=3600.0, description="when, on the bus's clock from enable [s]")
    count: PositiveInt = Field(1, le=100000, description="drop_frames: frames lost; encoder_glitch: samples glitched")


class ScriptedCommand(StrictModel):
    """One command of a scripted session (``[[hardware.commands]]``; exowalk.hardware.commands)."""

    at_s: float = Field(ge=0.0, le=3600.0, description="loop time the command is given at [s]")
    command: Literal["start", "stop", "faster", "slower", "longer", "shorter", "estop"] = Field(
        description="what is commanded (the vocabulary of every source)"
    )


class AdjustConfig(StrictModel):
    """What ``faster``/``slower`` and ``longer``/``shorter`` change, and how far (``[hardware.adjust]``).

    The walking speed and the step length are shares of the plan's. A command beyond a bound is
    refused (logged, shown); the fastest speed is also bounded by the drives: no joint of the
    faster gait above 90 % of its velocity limit (``hardware.safety.velocity_limit``)."""

    speed_step: float = Field(0.1, gt=0.0, le=0.5, description="each faster/slower multiplies the speed by 1 +- this")
    speed_min: float = Field(0.6, gt=0.0, le=1.0, description="slowest walking speed, a share of the plan's")
    speed_max: float = Field(1.3, ge=1.0, le=3.0, description="fastest walking speed, a share of the plan's "
                             "(PD with the paper's gains overshoots the knee's limit at 1.33 x: docs/hardware.md)")
    step_step: float = Field(0.1, gt=0.0, le=0.5,
                             description="each longer/shorter changes the step length by this share")
    step_min: float = Field(0.5, gt=0.0, le=1.0, description="shortest step, a share of the plan's step length")
    step_max: float = Field(1.3, ge=1.0, le=2.0,
                            description="longest step, a share of the plan's (the planner's reach may bound it)")

    @model_validator(mode="after")
    def _order(self) -> "AdjustConfig":
        if self.speed_min > self.speed_max or self.step_min > self.step_max:
            raise ValueError("speed_min/step_min must not exceed speed_max/step_max")
        return self


class ButtonsConfig(StrictModel):
    """Crutch buttons wired to one drive's digital inputs (CiA-402 0x60FD), read from the process
    image on CAN and EtherCAT (``[hardware.buttons]``)."""

    enabled: bool = Field(False, description="read crutch buttons from the drive's digital inputs")
    joint: Literal["lhp", "lkp", "rhp", "rkp", "rhr", "lhr"] = Field(
        "lhp", description="the joint whose drive the buttons are wired to"
    )
    bits: dict[str, int] = Field(
        default_factory=lambda: {"start": 17, "stop": 18, "faster": 19, "slower": 20},
        description="command -> bit of 0x60FD (bits 16-31 are the manufacturer's inputs; 16 is the e-stop input)",
        json_schema_extra=each(ge=0, le=31),
    )
    debounce_ms: float = Field(20.0, ge=0.0, le=1000.0, description="a press must hold this long to count [ms]")

    @field_validator("bits")
    @classmethod
    def _bits(cls, v: dict[str, int]) -> dict[str, int]:
        known = ("start", "stop", "faster", "slower", "longer", "shorter", "estop")
        for name, bit in v.items():
            if name not in known:
                raise ValueError(f"unknown command {name!r}; known: {', '.join(known)}")
            if not 0 <= int(bit) <= 31:
                raise ValueError(f"bit of {name!r} must be 0..31 (0x60FD is 32 bits), got {bit}")
            if int(bit) == 16 and name != "estop":
                raise ValueError(f"bit 16 is the drive's e-stop input (it e-stops the loop); {name!r} needs another")
        if len(set(v.values())) != len(v):
            raise ValueError(f"two commands share a bit: {v}")
        return v


_GAMEPAD_CODE = re.compile(r"^(?:(?:BTN|KEY)_[A-Z0-9_]+|ABS_HAT[0-3][XY][+-]|[0-9]{1,3})$")


class GamepadConfig(StrictModel):
    """A gamepad through Linux evdev (``[hardware.gamepad]``; the optional extra
    ``exowalk[gamepad]``; exowalk.hardware.inputs). A code is an evdev key or button name
    (``BTN_SOUTH``: the bottom face button, A on an Xbox pad, cross on a PlayStation one;
    ``BTN_TL``/``BTN_TR`` the shoulder buttons; ``BTN_MODE`` the centre one), a key's number
    (``"304"``), or one direction of a hat, the d-pad: ``ABS_HAT0Y-`` up, ``ABS_HAT0Y+`` down,
    ``ABS_HAT0X-`` left, ``ABS_HAT0X+`` right. ``evtest`` shows a device's codes."""

    enabled: bool = Field(False, description="read commands from a gamepad")
    device: str = Field(
        "", description="/dev/input/eventN, or the device's name (or a part of it); empty: the first device "
        "with gamepad buttons"
    )
    buttons: dict[str, str] = Field(
        default_factory=lambda: {"BTN_SOUTH": "start", "BTN_EAST": "stop", "BTN_TR": "faster", "BTN_TL": "slower",
                                 "ABS_HAT0Y-": "longer", "ABS_HAT0Y+": "shorter", "BTN_MODE": "estop"},
        description="evdev code -> command (a press gives the command once; releases and key repeats nothing)",
    )

    @field_validator("buttons")
    @classmethod
    def _codes(cls, v: dict[str, str]) -> dict[str, str]:
        known = ("start", "stop", "faster", "slower", "longer", "shorter", "estop")
        for code, name in v.items():
            if not _GAMEPAD_CODE.match(code) or (code.isdigit() and int(code) > 0x2FF):
                raise ValueError(f"{code!r} is not an evdev code (BTN_SOUTH, KEY_SPACE, a key number up to 767, "
                                 "or a hat direction such as ABS_HAT0Y-)")
            if name not in known:
                raise ValueError(f"unknown command {name!r} for {code}; known: {', '.join(known)}")
        return v


class LiveConfig(StrictModel):
    """The live view (``exowalk run --live``): Foxglove's WebSocket protocol, read-only (``[hardware.live]``)."""

    host: str = Field("127.0.0.1", description="address the server binds (127.0.0.1: this machine only)")
    port: int = Field(8765, ge=0, le=65535, description="TCP port (0: any free one)")
    rate_hz: float = Field(50.0, gt=0.0, le=1000.0, description="messages per second of each topic [Hz]")


class HardwareConfig(StrictModel):
    period: PositiveFloat = Field(0.001, description="loop period [s]")
    backend: Literal["sim", "mock", "canopen", "ethercat"] = Field(
        "sim", description="joint bus of `exowalk run` (its --backend overrides it)"
    )
    overrun_policy: Literal["count", "hold", "fade", "stop"] = Field(
        "hold",
        description="after an overrun: count it; hold the last torque for one cycle; fade out; stop (trip)",
    )
    max_consecutive_overruns: PositiveInt = Field(5, description="this many overruns in a row trip the supervisor")
    timing_clock: Literal["auto", "wall", "plant"] = Field(
        "auto",
        description="the clock the loop watchdog and the overrun rules judge: wall (the host's, as real drives "
        "see it) or plant (a backend whose plant advances only when written, `sim`: a host stall pauses the "
        "plant, so nothing moves unseen; the stalls are still measured and reported); auto: plant for such a "
        "backend, wall otherwise",
    )
    start_ramp: float = Field(2.0, ge=0.0, description="ramp from the current pose onto the gait [s]")
    stop_fade: float = Field(0.5, ge=0.0, description="torque fade on stop [s]")
    hold_time: float = Field(
        5.0, ge=0.0, le=3600.0,
        description="after a normal stop, hold the standing pose this long before the torque fades [s] "
        "(a second stop request fades at once)",
    )
    start_speed: float = Field(
        0.5, gt=0.0, le=1.0,
        description="the start's move to the plan's first pose peaks at this share of each joint's velocity limit",
    )
    realtime: bool = Field(True, description="try CPU affinity, SCHED_FIFO and mlockall")
    cpu: int | None = Field(None, ge=0, le=4095, description="CPU to pin the loop to (default: the last allowed one)")
    priority: int = Field(80, ge=1, le=99, description="SCHED_FIFO priority")
    spin: float = Field(0.0002, ge=0.0, description="busy-wait this long before each deadline [s]")
    log_flush: float = Field(0.02, gt=0.0, le=0.05, description="log writer drain interval [s] (<= 50 ms)")
    log_buffer: PositiveInt = Field(8192, description="ring-buffer rows between loop and log writer")
    drive: DriveConfig = Field(default_factory=DriveConfig)
    canopen: CanopenConfig = Field(default_factory=CanopenConfig)
    ethercat: EthercatConfig = Field(default_factory=EthercatConfig)
    safety: SafetyConfig = Field(default_factory=SafetyConfig)
    commands: list[ScriptedCommand] = Field(
        default_factory=list, description="a scripted session: the session starts standing and ends after its last "
        "command, once standing (or at --duration)"
    )
    adjust: AdjustConfig = Field(default_factory=AdjustConfig)
    buttons: ButtonsConfig = Field(default_factory=ButtonsConfig)
    gamepad: GamepadConfig = Field(default_factory=GamepadConfig)
    live: LiveConfig = Field(default_factory=LiveConfig)
    sim_faults: list[SimFault] = Field(
        default_factory=list, description="fault drills on the sim backend and the simulated CAN drives"
    )
