"""Command inputs: the terminal's keys, a gamepad (Linux evdev), crutch buttons on a drive.

Each is a :class:`~exowalk.hardware.commands.CommandSource`: ``poll(t)`` returns the command
names (:data:`~exowalk.hardware.commands.COMMANDS`) that arrived since the last poll, the
shared empty tuple :data:`~exowalk.hardware.commands.NONE` when none did; it never blocks and
never raises: a source that fails returns ``NONE`` from then on and says why in ``status``.
:func:`open_sources` opens those the configuration and the command line ask for.

**Keyboard** (:class:`KeyboardCommands`). The terminal in cbreak mode (no line editing; Ctrl-C
still signals), read without blocking, up to 256 bytes a poll; each key is one command, in the
order typed:

=========== ========= ===========================================================
key         command   note
=========== ========= ===========================================================
``s``       start
``q``       stop
``+`` ``=`` faster    ``=`` is ``+`` without the shift
``-``       slower
``]``       longer
``[``       shorter
space ``e`` estop     space counts wherever it comes, inside an escape sequence too
=========== ========= ===========================================================

Upper case works as lower case. A terminal's escape sequences (arrow and function keys:
``ESC [`` parameters final, ``ESC O`` x) are skipped whole, so an arrow key is not a ``[``;
a sequence cut by the end of a read is not carried over (a lone Esc never eats the next key).
End of input (a closed pipe, a hung-up terminal) or a read error: ``status`` says which.

**Gamepad** (:class:`GamepadCommands`, ``[hardware.gamepad]``, python-evdev: the extra
``exowalk[gamepad]``). The device's events are read without blocking (evdev opens it
``O_NONBLOCK``). A key event (``EV_KEY``) with value 1 (press) gives the command its code maps
to; 0 (release) and 2 (auto-repeat) give nothing, so a held button is one command. A hat (the
d-pad, ``EV_ABS`` ``ABS_HATnX``/``ABS_HATnY``, value -1, 0, +1) gives the command of
``ABS_HATnY-`` (up) etc. when it moves into that direction from another. An ``OSError`` on read
(``ENODEV``: unplugged) closes the device: ``NONE`` from then on, ``status`` says why.

**Crutch buttons** (:class:`ButtonCommands`, ``[hardware.buttons]``): bits of the digital
inputs 0x60FD of the drive of ``buttons.joint``, which every transport brings in its process
image (CANopen TPDO2, EtherCAT TxPDO) into ``JointState.inputs``. The source watches every
sample (``bus.watch_inputs``: the bus calls :meth:`ButtonCommands.sample` at the end of each
``read``, once per period ``P``, on the loop's thread), and debounces each bit by
:class:`Debounce` with ``H = ceil(debounce_ms / P)`` samples:

- a *run* of a bit is a maximal sequence of consecutive samples ``k0 .. k1`` with it set;
- a run is one press; it counts at sample ``k0 + H``, if it lasts that long
  (``k1 >= k0 + H``: held ``H P >= debounce_ms``), and only then: one command per press, at
  once when held long enough, a release gives nothing, a stuck button one command;
- a bit already set in the first sample (held, or stuck, when the source began watching) is
  no press until it is released, except the ``estop`` bit: an e-stop held from the start
  counts (``status`` names a bit held at start).

A press of real duration ``D`` sampled every ``P`` is set in at least ``floor(D / P)`` samples
and in samples less than ``D`` apart, so it counts for certain when ``D >= (H + 1) P`` (less
than ``debounce_ms + 2 P``) and never when ``D <= H P`` (so never when ``D <= debounce_ms``).

Bit 16 is the drive's e-stop input (it e-stops the loop through ``JointState.estop`` on every
bus); ``[hardware.buttons]`` may give it only to ``estop``. Commands fired between two polls
wait in a list of at most :data:`FIRED_LIMIT` (further ones are counted in ``dropped``): at
``POLL_CYCLES`` = 50 and a 20 ms debounce no hand fills it.
"""

from __future__ import annotations

import errno
import math
import os
import sys
from collections.abc import Mapping, Sequence

import numpy as np

from exowalk.errors import ExowalkError
from exowalk.hardware.commands import NONE, CommandSource, check_command
from exowalk.joints import INDEX

FIRED_LIMIT = 64  # commands a button source keeps between two polls
READ_BYTES = 256  # bytes of keyboard input read a poll

KEYS = {"s": "start", "q": "stop", "+": "faster", "=": "faster", "-": "slower", "]": "longer", "[": "shorter",
        " ": "estop", "e": "estop"}
_KEYMAP = {ord(k): v for k, v in KEYS.items()} | {ord(k.upper()): v for k, v in KEYS.items() if k.isalpha()}
KEYBOARD_HELP = ("keys: s start, q stop, + / - faster / slower, ] / [ longer / shorter step, "
                 "space or e e-stop")

EV_KEY, EV_ABS = 0x01, 0x03  # evdev event types (linux/input-event-codes.h)
GAMEPAD_EXTRA = "pip install 'exowalk[gamepad]'"


# -- the debounce ----------------------------------------------------------------------------------
def hold_samples(debounce_s: float, period: float) -> int:
    """``H = ceil(debounce / period)``: the samples after a press's first that it must last."""
    return max(0, int(math.ceil(debounce_s / period - 1e-9)))


class Debounce:
    """Presses of the ``bits`` of a word sampled once a period (see the module docstring).

    ``hold`` is ``H``; ``live_at_start`` a mask of bits that count when already set in the first
    sample. :meth:`sample` appends ``(bit, sample number)`` to ``fired`` for each press as it
    counts (in ``bits`` order within a sample), up to ``limit`` entries (then ``dropped``)."""

    def __init__(self, bits: Sequence[int], hold: int, live_at_start: int = 0, limit: int = FIRED_LIMIT):
        self.bits = [int(b) for b in bits]
        if any(not 0 <= b <= 31 for b in self.bits) or len(set(self.bits)) != len(self.bits):
            raise ValueError(f"bits must be distinct, in 0..31: {bits}")
        self._masks = [(b, 1 << b) for b in self.bits]
        self.mask = sum(m for _, m in self._masks)
        self.hold = int(hold)
        self.live = int(live_at_start) & self.mask
        self.limit = int(limit)
        self.k = -1  # samples taken - 1
        self.last = 0  # the previous sample, masked
        self.pending = 0  # bits in a run that has not counted yet
        self.held_at_start = 0  # bits set in the first sample that were not counted
        self._rise = [0] * 32  # sample number where each bit's run began
        self.fired: list[tuple[int, int]] = []
        self.dropped = 0

    def sample(self, word: int) -> None:
        w = int(word) & self.mask
        k = self.k = self.k + 1
        if k == 0:
            prev = w & ~self.live  # held at start: as if it had been set before
            self.held_at_start = prev
        else:
            prev = self.last
        if w != prev:
            rose = w & ~prev
            self.pending &= w  # a run that ended before it counted is forgotten
            if rose:
                for b, m in self._masks:
                    if rose & m:
                        self._rise[b] = k
                self.pending |= rose
        self.last = w
        if self.pending:
            for b, m in self._masks:
                if self.pending & m and k - self._rise[b] >= self.hold:
                    self.pending &= ~m
                    if len(self.fired) < self.limit:
                        self.fired.append((b, k))
                    else:
                        self.dropped += 1


class ButtonCommands:
    """Crutch buttons on the digital inputs 0x60FD of one drive (``[hardware.buttons]``).

    ``bus`` must have drive inputs (``watch_inputs``: CANopen, EtherCAT, mock); the source
    registers itself as the bus's input watcher until :meth:`close`."""

    name = "buttons"

    def __init__(self, bus, cfg):
        watch = getattr(bus, "watch_inputs", None)
        if watch is None:
            raise ExowalkError("hardware.buttons.enabled", f"the {getattr(bus, 'name', '?')} backend has no drive "
                               "digital inputs (0x60FD); crutch buttons need canopen, ethercat or mock")
        self.joint = INDEX[cfg.joint]
        self.joint_name = cfg.joint
        self._command = {int(bit): check_command(name, "hardware.buttons.bits") for name, bit in cfg.bits.items()}
        self.period = float(bus.period)
        live = sum(1 << b for b, name in self._command.items() if name == "estop")
        self.debounce = Debounce(list(self._command), hold_samples(cfg.debounce_ms * 1e-3, self.period), live)
        self._bus = bus
        watch(self)

    def sample(self, inputs: np.ndarray) -> None:
        """One sample of the drives' inputs (``JointState.inputs``), from the bus's read."""
        self.debounce.sample(inputs[self.joint])

    def poll(self, t: float) -> tuple[str, ...]:
        fired = self.debounce.fired
        if not fired:
            return NONE
        out = tuple(self._command[b] for b, _ in fired)
        fired.clear()
        return out

    @property
    def status(self) -> str:
        d = self.debounce
        parts = []
        if d.held_at_start:
            held = [f"bit {b} ({self._command[b]})" for b in d.bits if d.held_at_start & (1 << b)]
            parts.append(f"held when watching began, ignored until released: {', '.join(held)}")
        if d.dropped:
            parts.append(f"{d.dropped} presses dropped between two polls")
        return "; ".join(parts)

    def close(self) -> None:
        if self._bus is not None:
            self._bus.watch_inputs(None)
            self._bus = None


# -- the keyboard ----------------------------------------------------------------------------------
def parse_keys(data: bytes) -> tuple[str, ...]:
    """The commands of the keys in ``data``, in order (see the module docstring)."""
    out: list[str] = []
    i, n = 0, len(data)
    while i < n:
        c = data[i]
        if c == 0x1B:  # ESC: skip an escape sequence (arrow, function keys)
            if i + 1 < n and data[i + 1] == 0x5B:  # CSI: ESC [ parameters/intermediates final
                j = i + 2
                while j < n and 0x20 <= data[j] <= 0x3F:
                    if data[j] == 0x20:
                        out.append("estop")  # the space bar is an e-stop wherever it comes
                    j += 1
                i = j + 1  # the final byte
                continue
            if i + 1 < n and data[i + 1] == 0x4F:  # SS3: ESC O x (F1-F4, keypad)
                i += 3
                continue
            i += 1  # a lone ESC (or Alt+key): the key after it counts as itself
            continue
        cmd = _KEYMAP.get(c)
        if cmd is not None:
            out.append(cmd)
        i += 1
    return tuple(out) if out else NONE


class KeyboardCommands:
    """The terminal's keys (see the module docstring). ``fd``: the terminal (default stdin); a
    pipe works too (no cbreak then). :meth:`close` restores the terminal and the blocking mode."""

    name = "keyboard"
    help = KEYBOARD_HELP

    def __init__(self, fd: int | None = None):
        self.fd = sys.stdin.fileno() if fd is None else int(fd)
        self.status = ""
        self._old = None
        self._dead = False
        if os.isatty(self.fd):
            import termios
            import tty

            self._old = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        self._blocking = os.get_blocking(self.fd)
        os.set_blocking(self.fd, False)

    def poll(self, t: float) -> tuple[str, ...]:
        if self._dead:
            return NONE
        try:
            data = os.read(self.fd, READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return NONE
        except OSError as err:
            return self._fail(f"keyboard: read failed ({err.strerror or err})")
        if not data:
            return self._fail("keyboard: end of input")
        return parse_keys(data)

    def _fail(self, why: str) -> tuple[str, ...]:
        self._dead = True
        self.status = why
        return NONE

    def close(self) -> None:
        if self.fd < 0:
            return
        try:
            os.set_blocking(self.fd, self._blocking)
            if self._old is not None:
                import termios

                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._old)
        except OSError:
            pass  # the terminal is gone: nothing to restore
        self.fd = -1


# -- the gamepad -----------------------------------------------------------------------------------
def resolve_codes(buttons: Mapping[str, str], ecodes: Mapping[str, int]) -> dict[tuple[int, int, int], str]:
    """``[hardware.gamepad] buttons`` as ``(event type, code, direction) -> command``: a key or
    button ``(EV_KEY, code, 0)``, a hat's direction ``(EV_ABS, code, -1 | +1)``. ``ecodes``:
    evdev's names (``evdev.ecodes.ecodes``)."""
    out: dict[tuple[int, int, int], str] = {}
    for name, command in buttons.items():
        check_command(command, "hardware.gamepad.buttons")
        if name.isdigit():
            key = (EV_KEY, int(name), 0)
        elif name.startswith("ABS_HAT"):
            axis = name[:-1]
            if axis not in ecodes:
                raise ExowalkError("hardware.gamepad.buttons", f"{name!r}: evdev has no axis {axis}")
            key = (EV_ABS, int(ecodes[axis]), -1 if name.endswith("-") else 1)
        else:
            if name not in ecodes:
                raise ExowalkError("hardware.gamepad.buttons", f"{name!r}: evdev has no such key or button code")
            key = (EV_KEY, int(ecodes[name]), 0)
        out[key] = command
    return out


class GamepadCommands:
    """A gamepad (see the module docstring). ``device``: an evdev ``InputDevice`` (or anything
    with ``read()`` yielding events with ``type``, ``code``, ``value``, raising
    ``BlockingIOError`` when none wait, and ``close()``); ``codes``: :func:`resolve_codes`'s."""

    name = "gamepad"

    def __init__(self, device, codes: Mapping[tuple[int, int, int], str]):
        self._dev = device
        self.device_name = str(getattr(device, "name", "") or getattr(device, "path", "gamepad"))
        self._codes = dict(codes)
        self._hats = {code: 0 for t, code, d in self._codes if t == EV_ABS}  # each hat's direction
        self.status = ""

    def poll(self, t: float) -> tuple[str, ...]:
        dev = self._dev
        if dev is None:
            return NONE
        out: list[str] | None = None
        try:
            for ev in dev.read():
                cmd = self._event(ev.type, ev.code, ev.value)
                if cmd is not None:
                    if out is None:
                        out = []
                    out.append(cmd)
        except BlockingIOError:
            pass  # nothing (more) waiting
        except OSError as err:
            why = "unplugged" if err.errno in (errno.ENODEV, errno.ENXIO) else "read failed"
            self._lost(f"gamepad {self.device_name!r}: {why} ({err.strerror or err}); no commands from it")
        return tuple(out) if out else NONE

    def _event(self, type_: int, code: int, value: int) -> str | None:
        if type_ == EV_KEY:
            return self._codes.get((EV_KEY, code, 0)) if value == 1 else None
        if type_ == EV_ABS and code in self._hats:
            d = (value > 0) - (value < 0)
            if d == self._hats[code]:
                return None
            self._hats[code] = d
            return self._codes.get((EV_ABS, code, d)) if d else None
        return None

    def _lost(self, why: str) -> None:
        self.status = why
        dev, self._dev = self._dev, None
        try:
            dev.close()
        except Exception:
            pass

    def close(self) -> None:
        if self._dev is not None:
            dev, self._dev = self._dev, None
            try:
                dev.close()
            except Exception:
                pass


def _import_evdev():
    try:
        import evdev
    except ImportError:
        raise ExowalkError("hardware.gamepad", f"needs python-evdev: {GAMEPAD_EXTRA}") from None
    return evdev


def _is_gamepad(dev, ecodes) -> bool:
    try:
        keys = dev.capabilities().get(ecodes.EV_KEY, [])
    except Exception:
        return False
    return ecodes.BTN_SOUTH in keys  # BTN_GAMEPAD: the bottom face button every gamepad has


def open_gamepad(cfg) -> GamepadCommands:
    """The gamepad of ``[hardware.gamepad]``: ``device`` a path, a name (exact, else the first
    that contains it, either case), or empty (the first device with gamepad buttons)."""
    evdev = _import_evdev()
    ecodes = evdev.ecodes
    codes = resolve_codes(cfg.buttons, ecodes.ecodes)
    want = cfg.device
    if want.startswith("/"):
        try:
            dev = evdev.InputDevice(want)
        except OSError as err:
            raise ExowalkError("hardware.gamepad.device", f"cannot open {want}: {err.strerror or err} (reading "
                               "/dev/input needs the 'input' group or a udev rule)") from None
        return GamepadCommands(dev, codes)
    found = []
    for path in evdev.list_devices():
        try:
            found.append(evdev.InputDevice(path))
        except OSError:
            continue
    if not want:
        chosen = next((d for d in found if _is_gamepad(d, ecodes)), None)
    else:
        chosen = next((d for d in found if d.name == want), None) or next(
            (d for d in found if want.lower() in str(d.name).lower()), None)
    for d in found:
        if d is not chosen:
            d.close()
    if chosen is None:
        names = ", ".join(f"{d.name!r} ({d.path})" for d in found) or "none readable (the 'input' group?)"
        what = "no gamepad (a device with BTN_SOUTH)" if not want else f"no input device named {want!r}"
        raise ExowalkError("hardware.gamepad.device", f"{what}; found: {names}")
    return GamepadCommands(chosen, codes)


# -- all of them -----------------------------------------------------------------------------------
def _stdin_is_terminal() -> bool:
    try:
        return sys.stdin is not None and sys.stdin.isatty()
    except (ValueError, OSError):  # closed or detached
        return False


def open_sources(cfg, bus, keyboard: bool) -> list[CommandSource]:
    """The command sources of a session: the keyboard (``keyboard`` and stdin a terminal), the
    gamepad (``hardware.gamepad.enabled``), the crutch buttons on ``bus``
    (``hardware.buttons.enabled``). ``cfg``: an ExowalkConfig (or its ``hardware``). The script
    (``[[hardware.commands]]``, :class:`~exowalk.hardware.commands.ScriptedCommands`) is not
    among them: the session ends on it. One that cannot open raises a one-line
    :class:`~exowalk.errors.ExowalkError`, the others opened before it closed again."""
    hw = getattr(cfg, "hardware", cfg)
    sources: list[CommandSource] = []
    try:
        if keyboard and _stdin_is_terminal():
            sources.append(KeyboardCommands())
        if hw.gamepad.enabled:
            sources.append(open_gamepad(hw.gamepad))
        if hw.buttons.enabled:
            sources.append(ButtonCommands(bus, hw.buttons))
    except BaseException:
        for s in sources:
            s.close()
        raise
    return sources
