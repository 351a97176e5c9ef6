"""High-level drawing commands, the robot's states, and the (user-remappable) action-label mapping.

Commands (what a recognised action asks for) and states (what the controller is doing):

=========  ==================================================================================
command    effect
=========  ==================================================================================
NONE       nothing new: keep the state (an unmapped label, or no label this frame)
PEN_DOWN   press the pen on the board and hold still (state PEN_DOWN), from any state
PEN_UP     lift the pen and wipe the board (state INIT), from any state
RIGHT      pen down: move along +x of the board (state RIGHT); ignored in INIT
LEFT       pen down: move along -x of the board (state LEFT); ignored in INIT
FORWARD    pen down: move along +y of the board (state FORWARD); ignored in INIT
BACKWARD   pen down: move along -y of the board (state BACKWARD); ignored in INIT
PAUSE      pen down: hold still (state PAUSE); ignored in INIT
=========  ==================================================================================

Directions are the board frame's (:mod:`humar_jax.robot.scene`): x = right, y = forward (for the
default flat board in front of the robot: right = -y_world, forward = +x_world, away from the
base). The motion commands are ignored with the pen up (INIT): a drawing starts with PEN_DOWN.
The transition rules are the table :func:`transition_table` (an int array, so the controller can
index it under ``jit``).

The mapping from recognised labels to commands is data, :class:`CommandMap`: the paper's by default
(:func:`default_command_map`), or a user's from JSON (:func:`load_command_map`), e.g.
``{"sitting down": "PEN_DOWN", "walking": "PEN_UP"}``. Labels are the project's class names
(:data:`humar_jax.synth.actions.LABEL_NAMES`); the paper's "come sign by two arms" is the
project's ``"come sign two arms"``. :func:`per_step` holds a label stream's per-frame commands
over the physics steps; :func:`scripted_commands` builds a scripted sequence.
"""

from __future__ import annotations

import dataclasses
import enum
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from humar_jax.errors import ConfigError, InputFileError
from humar_jax.synth.actions import LABEL_NAMES


class Command(enum.IntEnum):
    NONE = 0
    PEN_DOWN = 1
    PEN_UP = 2
    RIGHT = 3
    LEFT = 4
    FORWARD = 5
    BACKWARD = 6
    PAUSE = 7


class State(enum.IntEnum):
    INIT = 0
    PEN_DOWN = 1
    RIGHT = 2
    LEFT = 3
    FORWARD = 4
    BACKWARD = 5
    PAUSE = 6


_MOTION = {Command.RIGHT: State.RIGHT, Command.LEFT: State.LEFT, Command.FORWARD: State.FORWARD,
           Command.BACKWARD: State.BACKWARD, Command.PAUSE: State.PAUSE}

#: Unit direction ``(x, y)`` in the board plane of each state, ``(n_states, 2)``.
STATE_DIRECTION = np.zeros((len(State), 2))
STATE_DIRECTION[State.RIGHT] = (1.0, 0.0)
STATE_DIRECTION[State.LEFT] = (-1.0, 0.0)
STATE_DIRECTION[State.FORWARD] = (0.0, 1.0)
STATE_DIRECTION[State.BACKWARD] = (0.0, -1.0)
#: Whether the pen is down in each state, ``(n_states,)``.
STATE_PEN_DOWN = np.array([s != State.INIT for s in State])


def transition_table() -> np.ndarray:
    """``(n_states, n_commands)`` int: ``table[state, command]`` is the next state (module docstring)."""
    table = np.zeros((len(State), len(Command)), dtype=np.int32)
    for s in State:
        for c in Command:
            if c == Command.NONE:
                nxt = s
            elif c == Command.PEN_UP:
                nxt = State.INIT
            elif c == Command.PEN_DOWN:
                nxt = State.PEN_DOWN
            else:
                nxt = State.INIT if s == State.INIT else _MOTION[c]
            table[s, c] = nxt
    return table


#: The paper's mapping (Li et al., the drawing experiment), in the project's label names.
PAPER_MAPPING: dict[str, str] = {
    "sitting down": "PEN_DOWN",
    "left arm picking": "RIGHT",
    "right arm picking": "LEFT",
    "two arms picking": "BACKWARD",
    "come sign two arms": "FORWARD",
    "stop sign": "PAUSE",
    "walking": "PEN_UP",
}


@dataclasses.dataclass(frozen=True)
class CommandMap:
    """Recognised label name -> :class:`Command`; labels not listed give ``Command.NONE``.

    ``pairs``: ``((label, command), ...)``, labels from ``LABEL_NAMES``, each at most once.
    """

    pairs: tuple[tuple[str, Command], ...]

    def __post_init__(self):
        seen = set()
        for label, cmd in self.pairs:
            if label not in LABEL_NAMES:
                raise ConfigError(f"CommandMap: unknown action label {label!r}; use one of {', '.join(LABEL_NAMES)}")
            if not isinstance(cmd, Command):
                raise ConfigError(f"CommandMap: {label!r} maps to {cmd!r}, not a Command")
            if label in seen:
                raise ConfigError(f"CommandMap: label {label!r} is mapped twice")
            seen.add(label)

    @staticmethod
    def from_dict(mapping: Mapping[str, str | Command]) -> "CommandMap":
        """From ``{label: command name or Command}``; unknown names raise :class:`ConfigError`."""
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"a command mapping must be a {{label: command}} object, got {type(mapping).__name__}")
        return CommandMap(tuple((str(k), _command(v)) for k, v in mapping.items()))

    def as_dict(self) -> dict[str, str]:
        return {label: cmd.name for label, cmd in self.pairs}

    def command_for(self, label: str | int | None) -> Command:
        """The command of a label name, or of a 1-based label id (``LABEL_NAMES[id - 1]``); ``None``,
        -1 or an unmapped label give ``Command.NONE``."""
        if label is None or (isinstance(label, (int, np.integer)) and label < 1):
            return Command.NONE
        if isinstance(label, (int, np.integer)):
            if label > len(LABEL_NAMES):
                raise ConfigError(f"label id {label} out of range 1..{len(LABEL_NAMES)}")
            label = LABEL_NAMES[label - 1]
        return dict(self.pairs).get(label, Command.NONE)

    def commands(self, labels: Iterable[str | int | None]) -> np.ndarray:
        """``(T,)`` int command codes of a label stream."""
        return np.array([int(self.command_for(x)) for x in labels], dtype=np.int32)


def _command(value: str | Command) -> Command:
    if isinstance(value, Command):
        return value
    try:
        return Command[str(value).upper()]
    except KeyError:
        raise ConfigError(f"unknown command {value!r}; use one of {', '.join(c.name for c in Command)}") from None


def default_command_map() -> CommandMap:
    """The paper's mapping, :data:`PAPER_MAPPING`."""
    return CommandMap.from_dict(PAPER_MAPPING)


def load_command_map(path: str | Path) -> CommandMap:
    """A mapping from a JSON file: ``{"label": "COMMAND", ...}`` (or that object under key ``"mapping"``)."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"command mapping file not found: {path}; write a JSON object "
                             '{"sitting down": "PEN_DOWN", ...}')
    try:
        obj = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path} is not valid JSON ({exc}); write a JSON object "
                             '{"sitting down": "PEN_DOWN", ...}') from exc
    if isinstance(obj, dict) and "mapping" in obj:
        obj = obj["mapping"]
    return CommandMap.from_dict(obj)


def scripted_commands(schedule: Sequence[tuple[Command | str, float]], dt_s: float) -> np.ndarray:
    """``(T,)`` int command codes per simulation step for ``[(command, duration_s), ...]``: each
    command is repeated over its duration (``round(duration_s / dt_s)`` steps), like a label stream
    that keeps recognising the same action."""
    if not dt_s > 0:
        raise ConfigError(f"dt_s must be > 0 s, got {dt_s}")
    out = []
    for cmd, dur in schedule:
        if not dur >= 0:
            raise ConfigError(f"scripted_commands: duration must be >= 0 s, got {dur} for {cmd}")
        out += [int(_command(cmd))] * int(round(dur / dt_s))
    return np.array(out, dtype=np.int32)


def per_step(commands_per_frame, frame_rate_hz: float, dt_s: float) -> np.ndarray:
    """``(T,)`` command codes per simulation step from ``(F,)`` codes per recognised frame at
    ``frame_rate_hz`` (each frame's command held until the next frame; ``T = floor(F / rate / dt)``)."""
    c = np.asarray(commands_per_frame)
    if c.ndim != 1 or not np.issubdtype(c.dtype, np.integer):
        raise ConfigError(f"commands_per_frame must be a (F,) int array, got shape {c.shape} dtype {c.dtype}")
    if not (frame_rate_hz > 0 and dt_s > 0):
        raise ConfigError(f"frame_rate_hz and dt_s must be > 0, got {frame_rate_hz} Hz, {dt_s} s")
    T = int(np.floor(c.size / frame_rate_hz / dt_s + 1e-9))
    frame = np.minimum(np.floor(np.arange(T) * dt_s * frame_rate_hz + 1e-9).astype(int), c.size - 1)
    return c[frame].astype(np.int32)
