"""Command inputs (exowalk.hardware.inputs): the debounce of the crutch buttons as properties
against a reference model, the keyboard over a pty and a pipe, the gamepad over a fake evdev
device and a fake evdev module, the configuration's one-line errors."""

from __future__ import annotations

import errno
import os
import sys
import termios
import types
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.config.hardware import ButtonsConfig, GamepadConfig
from exowalk.errors import ExowalkError
from exowalk.hardware.bus import JointState, MockBus
from exowalk.hardware.commands import COMMANDS, NONE, CommandSource
from exowalk.hardware.inputs import (
    EV_ABS,
    EV_KEY,
    KEYBOARD_HELP,
    KEYS,
    ButtonCommands,
    Debounce,
    GamepadCommands,
    KeyboardCommands,
    hold_samples,
    open_gamepad,
    open_sources,
    parse_keys,
    resolve_codes,
)
from exowalk.joints import INDEX


# -- the debounce ----------------------------------------------------------------------------------
def expected_presses(words, bits, hold, live=0):
    """The reference: per bit, each maximal run k0..k1 of samples with it set is one press and
    counts at k0 + hold if k1 >= k0 + hold; a run from sample 0 only for a live bit."""
    out = []
    for order, b in enumerate(bits):
        m = 1 << b
        k = 0
        while k < len(words):
            if words[k] & m:
                k0 = k
                while k < len(words) and words[k] & m:
                    k += 1
                k1 = k - 1
                if (k0 > 0 or live & m) and k1 >= k0 + hold:
                    out.append((k0 + hold, order, b))
            else:
                k += 1
    return [(b, k) for k, _, b in sorted(out)]


def _runs(draw, n_bits):
    """Random words: per bit, alternating released/pressed runs of random lengths."""
    length = draw(st.integers(1, 400))
    words = [0] * length
    for i in range(n_bits):
        k, on = 0, draw(st.booleans())
        while k < length:
            run = draw(st.integers(1, 30))
            if on:
                for s in range(k, min(k + run, length)):
                    words[s] |= 1 << i
            k += run
            on = not on
    return words


@st.composite
def sampled_buttons(draw):
    bits = draw(st.lists(st.integers(0, 31), min_size=1, max_size=4, unique=True))
    hold = draw(st.integers(0, 12))
    words_by_index = _runs(draw, len(bits))
    words = [sum(1 << bits[i] for i in range(len(bits)) if w >> i & 1) for w in words_by_index]
    noise = draw(st.integers(0, 2**32 - 1))  # bits that are no button: they must change nothing
    mask = sum(1 << b for b in bits)
    words = [w | (noise & ~mask) for w in words]
    live = draw(st.integers(0, 2**32 - 1)) & mask
    return bits, hold, words, live


@settings(max_examples=300, deadline=None)
@given(sampled_buttons())
def test_one_command_per_press_held_at_least_the_debounce(case):
    bits, hold, words, live = case
    d = Debounce(bits, hold, live_at_start=live, limit=10**6)
    for w in words:
        d.sample(w)
    assert d.fired == expected_presses(words, bits, hold, live)
    assert d.dropped == 0


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 0.2), st.floats(0.0005, 0.2)), min_size=1, max_size=12),
    st.floats(0.0, 0.05), st.floats(0.0, 1.0),
)
def test_in_real_time_a_press_counts_when_held_a_period_past_the_debounce_and_never_within_it(
        presses, debounce, phase):
    """Presses of real durations D, sampled every P = 1 ms from a random phase, H P the debounce
    in whole periods: one command for each D >= (H + 1) P, none for any D <= H P (so none for
    D <= debounce), never more than one a press."""
    P = 0.001
    cfg = ButtonsConfig(enabled=True, joint="rkp", bits={"faster": 21}, debounce_ms=debounce * 1e3)
    bus = MockBus(P)
    src = ButtonCommands(bus, cfg)
    H = src.debounce.hold
    assert H == hold_samples(debounce, P) and (H - 1) * P < debounce <= H * P + 1e-12
    spans, t = [], 0.01 + phase * P
    for hold, gap in presses:  # (press duration, release after it)
        spans.append((t, t + hold))
        t += hold + gap + P  # a release lasts at least one sample
    j, state = INDEX["rkp"], JointState()
    for k in range(int(t / P) + 2):
        tk = k * P
        bus.inputs[j] = (1 << 21) if any(a <= tk < b for a, b in spans) else 0
        bus.read(state)
    got = src.poll(t)
    assert set(got) <= {"faster"}
    sure = sum(b - a >= (H + 1) * P + 1e-9 for a, b in spans)
    possible = sum(b - a > H * P - 1e-9 for a, b in spans)
    assert sure <= len(got) <= possible


def test_a_stuck_button_gives_one_command_and_a_bouncing_one_none():
    bus = MockBus(0.001)
    src = ButtonCommands(bus, ButtonsConfig(enabled=True, joint="lhp", bits={"stop": 18}, debounce_ms=20))
    assert src.debounce.hold == 20
    st_ = JointState()
    for k in range(300):  # contact bounce: 3 ms on, 2 ms off
        bus.inputs[0] = (1 << 18) if k % 5 < 3 else 0
        bus.read(st_)
    assert src.poll(0.3) is NONE
    bus.inputs[0] = 1 << 18
    for _ in range(5000):  # then held, stuck for 5 s
        bus.read(st_)
    assert src.poll(5.3) == ("stop",)
    assert src.poll(5.4) is NONE
    assert st_.inputs[0] == 1 << 18  # the raw word is in the JointState
    src.close()
    assert bus.input_watch is None


def test_held_at_start_is_no_press_until_released_but_an_estop_counts():
    bus = MockBus(0.004)
    cfg = ButtonsConfig(enabled=True, joint="rhp", bits={"start": 17, "estop": 22}, debounce_ms=8)
    j, st_ = INDEX["rhp"], JointState()
    bus.inputs[j] = (1 << 17) | (1 << 22)
    src = ButtonCommands(bus, cfg)
    for _ in range(10):
        bus.read(st_)
    assert src.poll(0.04) == ("estop",)
    assert "bit 17 (start)" in src.status
    bus.inputs[j] = 0
    bus.read(st_)
    bus.inputs[j] = 1 << 17
    for _ in range(3):
        bus.read(st_)
    assert src.poll(0.06) == ("start",)  # held 8 ms = 2 periods: counts at the third sample


def test_hold_samples_is_the_debounce_in_whole_periods():
    assert hold_samples(0.020, 0.004) == 5 and hold_samples(0.020, 0.001) == 20
    assert hold_samples(0.021, 0.004) == 6 and hold_samples(0.0, 0.004) == 0


def test_a_burst_between_two_polls_is_bounded():
    d = Debounce([3], 0, limit=4)
    for k in range(100):
        d.sample(8 if k % 2 else 0)
    assert len(d.fired) == 4 and d.dropped == 46


def test_buttons_need_a_bus_with_drive_inputs():
    sim_like = types.SimpleNamespace(name="sim", period=0.001)  # the sim backend has no 0x60FD
    with pytest.raises(ExowalkError) as e:
        ButtonCommands(sim_like, ButtonsConfig(enabled=True))
    assert e.value.field == "hardware.buttons.enabled" and "sim" in e.value.problem


def test_bit_16_is_the_estop_input_and_only_estop_may_have_it():
    with pytest.raises(ExowalkError) as e:
        config_from_dict({"hardware": {"buttons": {"bits": {"start": 16}}}})
    assert e.value.field.startswith("hardware.buttons.bits") and "e-stop" in e.value.problem
    assert config_from_dict({"hardware": {"buttons": {"bits": {"estop": 16}}}}).hardware.buttons.bits == {"estop": 16}
    assert 16 not in ButtonsConfig().bits.values()


# -- the keyboard ----------------------------------------------------------------------------------
_ESCAPES = [b"\x1b[A", b"\x1b[B", b"\x1b[C", b"\x1b[D", b"\x1b[1;5C", b"\x1b[15~", b"\x1bOP", b"\x1b[[A"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(st.sampled_from(sorted(KEYS) + ["S", "Q", "E", "x", "1", "\n"]),
                          st.sampled_from(_ESCAPES)), max_size=40))
def test_each_key_is_its_command_in_order_and_escape_sequences_are_none(parts):
    data = b"".join(p if isinstance(p, bytes) else p.encode() for p in parts)
    want = tuple(KEYS[p.lower()] for p in parts if isinstance(p, str) and p.lower() in KEYS)
    assert parse_keys(data) == want
    assert set(want) <= set(COMMANDS)


def test_a_lone_escape_does_not_eat_the_next_key():
    assert parse_keys(b"\x1b ") == ("estop",)
    assert parse_keys(b"\x1b") is NONE
    assert parse_keys(b"\x1b[1 A") == ("estop",)  # a space inside a sequence is still the space bar


def _poll_until(src, n, tries=2000):
    got = []
    for _ in range(tries):
        got += src.poll(0.0)
        if len(got) >= n:
            break
        os.sched_yield()
    return tuple(got)


def test_the_keyboard_over_a_pty_in_cbreak_mode_and_restored():
    master, slave = os.openpty()
    try:
        before = termios.tcgetattr(slave)
        src = KeyboardCommands(fd=slave)
        assert isinstance(src, CommandSource) and src.help == KEYBOARD_HELP and "s start" in src.help
        attrs = termios.tcgetattr(slave)
        assert not attrs[3] & termios.ICANON and not attrs[3] & termios.ECHO  # cbreak: key by key
        assert attrs[3] & termios.ISIG  # Ctrl-C still signals
        assert src.poll(0.0) is NONE  # nothing typed: no wait
        os.write(master, b"s+\x1b[A-][q E")  # no Enter: cbreak hands each key at once
        assert _poll_until(src, 8) == ("start", "faster", "slower", "longer", "shorter", "stop", "estop", "estop")
        src.close()
        assert termios.tcgetattr(slave) == before and os.get_blocking(slave)
    finally:
        os.close(master)
        os.close(slave)


def test_the_keyboard_over_a_pipe_and_its_end():
    r, w = os.pipe()
    try:
        src = KeyboardCommands(fd=r)
        os.write(w, b"sq")
        assert _poll_until(src, 2) == ("start", "stop")
        os.close(w)
        w = -1
        assert src.poll(0.0) is NONE and src.status == "keyboard: end of input"
        assert src.poll(0.1) is NONE
        src.close()
    finally:
        os.close(r)
        if w >= 0:
            os.close(w)


# -- the gamepad -----------------------------------------------------------------------------------
ECODES = {"BTN_SOUTH": 0x130, "BTN_EAST": 0x131, "BTN_NORTH": 0x133, "BTN_WEST": 0x134, "BTN_TL": 0x136,
          "BTN_TR": 0x137, "BTN_MODE": 0x13C, "KEY_SPACE": 57, "ABS_HAT0X": 0x10, "ABS_HAT0Y": 0x11, "ABS_X": 0}


class Ev:
    def __init__(self, type_, code, value):
        self.type, self.code, self.value = type_, code, value


class FakePad:
    """Reads like evdev's InputDevice: ``read()`` yields what waits, BlockingIOError when
    nothing does, OSError(ENODEV) once unplugged."""

    def __init__(self, name="Fake Pad", path="/dev/input/event7", keys=(0x130,)):
        self.name, self.path, self._keys = name, path, list(keys)
        self.queue: deque = deque()
        self.unplugged = False
        self.closed = False

    def push(self, *events):
        self.queue.extend(Ev(*e) for e in events)

    def read(self):
        if self.unplugged:
            raise OSError(errno.ENODEV, "No such device")
        if not self.queue:
            raise BlockingIOError(errno.EAGAIN, "Resource temporarily unavailable")
        batch = list(self.queue)
        self.queue.clear()
        yield from batch

    def capabilities(self):
        return {EV_KEY: self._keys}

    def close(self):
        self.closed = True


def _pad(buttons=None):
    dev = FakePad()
    codes = resolve_codes(GamepadConfig().buttons if buttons is None else buttons, ECODES)
    return dev, GamepadCommands(dev, codes)


def test_a_press_is_one_command_releases_and_repeats_none():
    dev, pad = _pad()
    assert pad.poll(0.0) is NONE
    S, E, TR = ECODES["BTN_SOUTH"], ECODES["BTN_EAST"], ECODES["BTN_TR"]
    dev.push((EV_KEY, S, 1), (0, 0, 0), (EV_KEY, S, 2), (EV_KEY, S, 2), (EV_KEY, S, 0),
             (EV_KEY, TR, 1), (EV_KEY, TR, 0), (EV_KEY, E, 1), (EV_KEY, 0x999, 1))
    assert pad.poll(0.05) == ("start", "faster", "stop")
    assert pad.poll(0.10) is NONE


def test_the_dpad_hat_gives_a_command_per_move_into_a_direction():
    dev, pad = _pad()
    Y = ECODES["ABS_HAT0Y"]
    dev.push((EV_ABS, Y, -1), (EV_ABS, Y, -1), (EV_ABS, Y, 0), (EV_ABS, Y, 1), (EV_ABS, Y, -1),
             (EV_ABS, ECODES["ABS_X"], 200), (EV_ABS, ECODES["ABS_HAT0X"], 1))
    assert pad.poll(0.0) == ("longer", "shorter", "longer")


def test_unplugged_gives_none_from_then_on_and_says_why():
    dev, pad = _pad()
    dev.push((EV_KEY, ECODES["BTN_MODE"], 1))
    assert pad.poll(0.0) == ("estop",)
    dev.unplugged = True
    assert pad.poll(0.05) is NONE
    assert "unplugged" in pad.status and "Fake Pad" in pad.status and dev.closed
    dev.unplugged = False
    dev.push((EV_KEY, ECODES["BTN_SOUTH"], 1))
    assert pad.poll(0.10) is NONE


def test_codes_by_name_number_and_hat_direction():
    codes = resolve_codes({"BTN_SOUTH": "start", "57": "estop", "ABS_HAT0X+": "faster", "ABS_HAT0X-": "slower"},
                          ECODES)
    assert codes == {(EV_KEY, 0x130, 0): "start", (EV_KEY, 57, 0): "estop", (EV_ABS, 0x10, 1): "faster",
                     (EV_ABS, 0x10, -1): "slower"}
    with pytest.raises(ExowalkError) as e:
        resolve_codes({"BTN_NOSUCH": "start"}, ECODES)
    assert e.value.field == "hardware.gamepad.buttons" and "BTN_NOSUCH" in e.value.problem


@pytest.mark.parametrize("buttons, word", [({"btn_south": "start"}, "not an evdev code"),
                                          ({"BTN_SOUTH": "jump"}, "unknown command"),
                                          ({"999": "stop"}, "not an evdev code")])
def test_a_bad_gamepad_map_is_one_line_naming_the_field(buttons, word):
    with pytest.raises(ExowalkError) as e:
        config_from_dict({"hardware": {"gamepad": {"buttons": buttons}}})
    assert e.value.field.startswith("hardware.gamepad.buttons") and word in e.value.problem
    assert "\n" not in str(e.value)


@pytest.fixture
def fake_evdev(monkeypatch):
    """A stand-in for python-evdev: three devices, a keyboard, a mouse, a pad."""
    devices = {"/dev/input/event0": FakePad("AT Translated Set 2 keyboard", "/dev/input/event0", keys=(57,)),
               "/dev/input/event1": FakePad("Logitech Mouse", "/dev/input/event1", keys=(0x110,)),
               "/dev/input/event2": FakePad("Xbox Wireless Controller", "/dev/input/event2")}
    mod = types.ModuleType("evdev")
    mod.ecodes = types.SimpleNamespace(ecodes=ECODES, EV_KEY=EV_KEY, BTN_SOUTH=0x130)

    def open_device(path):
        if path not in devices:
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", path)
        devices[path].opened = True
        return devices[path]

    mod.InputDevice = open_device
    mod.list_devices = lambda: sorted(devices)
    monkeypatch.setitem(sys.modules, "evdev", mod)
    return devices


@pytest.mark.parametrize("device", ["", "Xbox Wireless Controller", "xbox", "/dev/input/event2"])
def test_the_gamepad_is_found_by_path_name_or_as_the_first_gamepad(fake_evdev, device):
    pad = open_gamepad(GamepadConfig(enabled=True, device=device))
    assert pad.device_name == "Xbox Wireless Controller"
    assert all(d.closed or not getattr(d, "opened", False) for p, d in fake_evdev.items() if p != "/dev/input/event2")
    assert not fake_evdev["/dev/input/event2"].closed
    fake_evdev["/dev/input/event2"].push((EV_KEY, 0x130, 1))
    assert pad.poll(0.0) == ("start",)


@pytest.mark.parametrize("device, word", [("Joystick 9000", "no input device named 'Joystick 9000'"),
                                          ("/dev/input/event9", "cannot open /dev/input/event9")])
def test_a_missing_gamepad_is_one_line_naming_the_device(fake_evdev, device, word):
    with pytest.raises(ExowalkError) as e:
        open_gamepad(GamepadConfig(enabled=True, device=device))
    assert e.value.field == "hardware.gamepad.device" and word in e.value.problem


def test_without_evdev_a_configured_gamepad_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "evdev", None)  # import evdev -> ImportError
    cfg = ExowalkConfig()
    cfg.hardware.gamepad.enabled = True
    with pytest.raises(ExowalkError) as e:
        open_sources(cfg, MockBus(), keyboard=False)
    assert e.value.field == "hardware.gamepad" and "exowalk[gamepad]" in e.value.problem


# -- the factory -----------------------------------------------------------------------------------
def test_open_sources_opens_what_is_asked_and_closes_them_on_a_failure(fake_evdev, monkeypatch):
    cfg = ExowalkConfig()
    assert open_sources(cfg, MockBus(), keyboard=False) == []
    cfg.hardware.gamepad.enabled = True
    cfg.hardware.buttons.enabled = True
    bus = MockBus()
    srcs = open_sources(cfg, bus, keyboard=True)  # stdin is no terminal under pytest: no keyboard
    assert [s.name for s in srcs] == ["gamepad", "buttons"] and bus.input_watch is srcs[1]
    assert all(isinstance(s, CommandSource) for s in srcs)
    for s in srcs:
        s.close()
    sim_like = types.SimpleNamespace(name="sim", period=0.001)
    with pytest.raises(ExowalkError):
        open_sources(cfg, sim_like, keyboard=False)
    assert fake_evdev["/dev/input/event2"].closed  # the gamepad opened before it is closed again


def test_the_watcher_keeps_no_memory_per_sample():
    """It runs in every read of the 1 ms loop: idle or held, it allocates nothing that stays."""
    import tracemalloc

    bus = MockBus(0.001)
    src = ButtonCommands(bus, ButtonsConfig(enabled=True))
    st_ = JointState()
    for word in (0, 1 << 17):
        bus.inputs[0] = word
        for _ in range(50):
            bus.read(st_)
        tracemalloc.start()
        for _ in range(4000):
            bus.read(st_)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak < 2048, (word, peak)
    assert src.poll(4.1) == ("start",)


def test_the_fault_drills_wrapper_passes_the_inputs_on():
    from exowalk.hardware.faults import DrillBus

    inner = MockBus(0.001)
    bus = DrillBus(inner, ExowalkConfig().hardware, [])
    src = ButtonCommands(bus, ButtonsConfig(enabled=True, bits={"longer": 30}, debounce_ms=0))
    st_ = JointState()
    bus.read(st_)
    inner.inputs[0] = 1 << 30
    bus.read(st_)
    assert inner.input_watch is src and src.poll(0.0) == ("longer",)
