"""Commands during a session: one vocabulary, small sources, and the logbook.

Every input that can command a session -- the terminal's keys, a gamepad, crutch buttons on
a drive's digital inputs, a script in the config -- is a :class:`CommandSource`: an object
with a ``name`` and a ``poll(t)`` that returns the command names that arrived since the last
poll (an empty tuple, allocated once, when none did). The loop polls its sources in the slack
of a cycle every :data:`POLL_CYCLES` cycles, never on the cycle's critical path, and hands
each name to the session (:mod:`~exowalk.hardware.session`), which accepts or refuses it.

The vocabulary (:data:`COMMANDS`), the same for every source:

=========== ==================================================================================
``start``   standing -> walking: the walk begins (its weight shift first).
``stop``    walking -> stopping -> standing: the current step ends, the stopping step follows.
            In standing, a stop ends the session: the torque fades (standing -> fade -> off).
``faster``  walking: from the next step boundary ``1 + hardware.adjust.speed_step`` times faster.
``slower``  walking: ... that much slower.
``longer``  walking: from the next step boundary ``hardware.adjust.step_step`` (a share) longer.
``shorter`` walking: ... that much shorter.
``estop``   any state -> e-stop (the supervisor's safe state: damp, then off).
=========== ==================================================================================

Each command is written to the :class:`CommandBook` (``session.json``'s ``commands``): when
it was taken (loop time and wall time), from which source, accepted or refused with the
reason, and when it took effect (the step boundary where a change of gait began, the cycle a
stop left the gait). The log's ``command`` column holds, per cycle, the index + 1 in
:data:`COMMANDS` of a command taken in that cycle (0: none).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from exowalk.errors import ExowalkError

COMMANDS = ("start", "stop", "faster", "slower", "longer", "shorter", "estop")
COMMAND_INDEX = {name: i for i, name in enumerate(COMMANDS)}
POLL_CYCLES = 50  # cycles between two polls of the sources (50 ms at 1 kHz)
NONE: tuple[str, ...] = ()  # what a source returns when nothing arrived (no allocation)
BOOK_LIMIT = 10_000  # entries kept in the logbook; later ones are counted, not stored


def check_command(name: str, where: str = "command") -> str:
    """The command ``name`` if it is one of :data:`COMMANDS`, else a one-line error naming it."""
    if name not in COMMAND_INDEX:
        raise ExowalkError(where, f"unknown command {name!r}; known: {', '.join(COMMANDS)}")
    return name


@runtime_checkable
class CommandSource(Protocol):
    """Where commands come from. ``poll`` must not block and must not raise: a source that
    fails (a gamepad unplugged) returns :data:`NONE` from then on and says why in ``status``.
    A source with ``every_cycle = True`` is polled every cycle (it must cost a few hundred
    nanoseconds), the others every :data:`POLL_CYCLES`."""

    name: str

    def poll(self, t: float) -> tuple[str, ...]:
        """The command names that arrived since the last poll (loop time ``t`` [s])."""
        ...

    def close(self) -> None:
        ...


class ScriptedCommands:
    """``[[hardware.commands]]``: each ``command`` at loop time ``at_s``, in the order given
    (entries at the same time keep their order). ``done`` once the last one was handed out."""

    name = "script"
    every_cycle = True  # cheap (an index compare): polled each cycle, so a command lands on its own tick

    def __init__(self, script):
        items = [(float(c.at_s), check_command(c.command, "hardware.commands")) for c in script]
        self._items = sorted(items, key=lambda x: x[0])  # stable: same-time entries keep their order
        self._next = 0
        self.status = ""

    @property
    def last_at(self) -> float:
        return self._items[-1][0] if self._items else 0.0

    @property
    def done(self) -> bool:
        return self._next >= len(self._items)

    def poll(self, t: float) -> tuple[str, ...]:
        items, i = self._items, self._next
        if i >= len(items) or items[i][0] > t + 1e-12:
            return NONE
        j = i
        while j < len(items) and items[j][0] <= t + 1e-12:
            j += 1
        self._next = j
        return tuple(name for _, name in items[i:j])

    def close(self) -> None:
        pass


@dataclass
class Entry:
    """One command in the logbook."""

    command: str
    source: str
    t: float  # loop time it was taken [s]
    wall_time: float  # UNIX time it was taken [s]
    state: str  # the session's state when it was taken
    accepted: bool
    reason: str = ""  # why refused, or what it will do
    effect_t: float | None = None  # loop time it took effect [s] (None: not yet, or never)
    effect: str = ""  # what it did when it took effect


class CommandBook:
    """The logbook of a session's commands (``session.json``'s ``commands``), in arrival order.

    Past :data:`BOOK_LIMIT` entries, further ones are only counted (``dropped``): a burst of
    commands cannot grow the loop's memory without bound."""

    def __init__(self, limit: int = BOOK_LIMIT):
        self.entries: list[Entry] = []
        self.limit = int(limit)
        self.dropped = 0
        self.counts = {"accepted": 0, "refused": 0}

    def add(self, command: str, source: str, t: float, state: str, accepted: bool, reason: str = "") -> Entry | None:
        self.counts["accepted" if accepted else "refused"] += 1
        if len(self.entries) >= self.limit:
            self.dropped += 1
            return None
        e = Entry(command, source, float(t), time.time(), state, bool(accepted), reason)
        self.entries.append(e)
        return e

    def summary(self) -> dict:
        return {"entries": [e.__dict__ for e in self.entries], "accepted": self.counts["accepted"],
                "refused": self.counts["refused"], "not_stored": self.dropped}
