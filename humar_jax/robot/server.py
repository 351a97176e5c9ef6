"""The robot process: the recogniser's UDP datagrams -> a decoder -> commands -> the KUKA pen
simulation in C MuJoCo, paced by the wall clock (``humar robot``; docs/robot.md, "The robot process").

One loop, every ``loop_period_s`` (20 ms):

1. **Physics to the wall clock.** The simulation runs the 2 ms steps of :mod:`humar_jax.robot.control`
   (``mj_step1``, the control law, ``mj_step2``, as :func:`control.simulate`) until its time reaches
   the wall clock. A command is applied at the step of the wall time its datagram was *received* (so
   the loop period adds no latency and no jitter; only the 2 ms step quantises it). When the physics
   cannot keep up by more than ``max_lag_s``, the simulation slips behind the wall clock (counted).
2. **Datagrams until the next period.** :class:`~humar_jax.io.udp.ActionReceiver` drops and counts
   garbage, truncated, corrupted and replayed (duplicate, late) datagrams. An accepted one whose
   flags say the recogniser has no recognition yet (``ignore_flags``), or whose probabilities are
   absent (all zero), keeps the link alive but is not decoded; one that lacks a label group the
   command map needs (or has another class count) is *unusable*: counted, and it does not keep the
   link alive. The others feed each needed group's probabilities to its decoder
   (:mod:`humar_jax.robot.decoders`, the same ``step`` as the offline trials); a *new* confirmation of
   a mapped label emits its command once (the lower group's wins when both emit on one datagram, as
   :func:`humar_jax.robot.trials.decode_commands`).
3. **A silent sender.** No usable datagram for ``hold_s``: the robot holds its state (logged); for
   ``pause_s``: it goes to ``PAUSE`` (pen stays where it is, motion stops; in ``INIT`` nothing
   changes), at exactly ``last datagram + pause_s``. When datagrams return, the state from before the
   pause is restored (the decoder's confirmed label did not change meanwhile, so no command would
   restore it). A new session id (a restarted sender) is accepted and logged; the decoders keep their
   state (a re-confirmation of the same label after a restart would repeat its command: a second
   PEN_UP would wipe the board).

Everything that happens is an :class:`Event` (``confirm``, ``command``, ``state``, ``link``,
``session``, ``ink``); :func:`write_outputs` writes the log (CSV), the ink trace (JSON or CSV, board metres) and a
PNG of the board, all staged (:func:`humar_jax.safe_io.staged`: all or none).
"""

from __future__ import annotations

import collections
import dataclasses
import time
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import mujoco
import numpy as np

from humar_jax import interrupts
from humar_jax.errors import ConfigError
from humar_jax.io.udp import DROP_REASONS, FLAGS, ActionMessage, ActionReceiver
from humar_jax.robot import commands as cmds
from humar_jax.robot import control, decoders, scene, trials

#: Datagram flags whose frames carry no recognition yet (not decoded; the link stays alive).
DEFAULT_IGNORE_FLAGS = ("calibrating", "recognizer_warming", "person_lost")
#: Label groups of the datagram (``humar live``'s recogniser) and their label names, group-local order.
GROUP_NAMES = {"lower": trials.LOWER_NAMES, "upper": trials.UPPER_NAMES}
#: The state each state is restored by, after a link pause (a command whose transition leads there).
_RESTORE = {cmds.State.INIT: cmds.Command.NONE, cmds.State.PEN_DOWN: cmds.Command.PEN_DOWN,
            cmds.State.RIGHT: cmds.Command.RIGHT, cmds.State.LEFT: cmds.Command.LEFT,
            cmds.State.FORWARD: cmds.Command.FORWARD, cmds.State.BACKWARD: cmds.Command.BACKWARD,
            cmds.State.PAUSE: cmds.Command.PAUSE}


@dataclasses.dataclass(frozen=True)
class ServerConfig:
    """``hold_s`` / ``pause_s``: silence before the robot holds / pauses (``0 < hold_s <= pause_s``);
    ``loop_period_s``: the loop's period (receive, then physics); ``max_lag_s``: how far the physics may
    fall behind the wall clock before it slips; ``record_every_steps``: the ink and trace sampling;
    ``p_start_board_m``: where the pen starts, hovering (board x, y; the offline rollouts' default);
    ``ignore_flags``: datagram flags (names of :data:`humar_jax.io.udp.FLAGS`) whose frames are not decoded."""

    hold_s: float = 0.5
    pause_s: float = 2.0
    loop_period_s: float = 0.02
    max_lag_s: float = 0.25
    record_every_steps: int = 5
    p_start_board_m: tuple[float, float] = (-0.075, -0.075)
    ignore_flags: tuple[str, ...] = DEFAULT_IGNORE_FLAGS

    def __post_init__(self):
        if not (0 < self.hold_s <= self.pause_s < 1e6):
            raise ConfigError(f"need 0 < hold_s <= pause_s, got hold {self.hold_s} s, pause {self.pause_s} s")
        if not (1e-3 <= self.loop_period_s <= 0.2 and self.loop_period_s < self.hold_s):
            raise ConfigError(f"loop_period_s must be in [0.001, 0.2] s and below hold_s, got {self.loop_period_s}")
        if not self.max_lag_s >= self.loop_period_s or not 1 <= int(self.record_every_steps) <= 1000:
            raise ConfigError("need max_lag_s >= loop_period_s and record_every_steps in 1..1000")
        unknown = set(self.ignore_flags) - set(FLAGS.values())
        if unknown:
            raise ConfigError(f"unknown datagram flag(s) {', '.join(sorted(unknown))}; use {', '.join(FLAGS.values())}")

    @property
    def ignore_mask(self) -> int:
        return sum(bit for bit, name in FLAGS.items() if name in self.ignore_flags)


class Event(NamedTuple):
    """``t_s``: wall time since the server started; ``t_sim_s``: the simulation's time at it (for a
    command or state: the step it took effect); ``kind``: ``confirm`` / ``command`` / ``state`` /
    ``link`` / ``session`` / ``ink`` (wiped); ``value``: the label, command, state, link status or session; ``detail``."""

    t_s: float
    t_sim_s: float
    kind: str
    value: str
    detail: str = ""


def used_groups(cmap: cmds.CommandMap) -> dict[str, np.ndarray]:
    """The label groups ``cmap`` maps a label of to a command, each with its ``(C,)`` command table."""
    tables = dict(zip(("lower", "upper"), trials.command_tables(cmap)))
    used = {g: t for g, t in tables.items() if (t != cmds.Command.NONE).any()}
    if not used:
        raise ConfigError("the command map maps no label to a command; map e.g. {\"sitting down\": \"PEN_DOWN\"}")
    return used


_step = jax.jit(decoders.step)


class RobotServer:
    """The loop of the module docstring on ``receiver``. ``decoder``: a :class:`~decoders.VoteConfig` or
    :class:`~decoders.CusumConfig` (default the paper's vote buffer), one per group; ``command_map``
    (default the paper's); ``viewer``: a MuJoCo passive-viewer handle's factory
    (``mujoco.viewer.launch_passive``) or ``None`` (headless); ``on_event``: called with every Event."""

    def __init__(self, receiver: ActionReceiver, decoder=None, command_map: cmds.CommandMap | None = None,
                 config: ServerConfig | None = None, scene_cfg: scene.SceneConfig | None = None,
                 control_cfg: control.ControlConfig | None = None, viewer: Callable | None = None,
                 on_event: Callable[[Event], None] | None = None):
        self.rx = receiver
        self.config = ServerConfig() if config is None else config
        self.decoder = decoders.paper_vote_config() if decoder is None else decoder
        self.command_map = cmds.default_command_map() if command_map is None else command_map
        self.tables = used_groups(self.command_map)
        self.scene_cfg = scene.default_config() if scene_cfg is None else scene_cfg
        self.control_cfg = control.default_config() if control_cfg is None else control_cfg
        self.on_event = on_event
        self.model = scene.load_model(self.scene_cfg)
        self.ids = scene.scene_ids(self.model)
        q0 = control.start_posture(self.model, self.scene_cfg, self.control_cfg, self.config.p_start_board_m)
        self.consts = control.make_constants(self.model, self.scene_cfg, self.control_cfg, q0)
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:self.model.nu] = q0
        mujoco.mj_forward(self.model, self.data)
        self.state = control.initial_state(self.consts, control.observe(self.model, self.data, self.ids["mount_site"]))
        self.dt = float(self.model.opt.timestep)
        self.dec_state = {g: decoders.init(self.decoder, t.size) for g, t in self.tables.items()}
        for g, t in self.tables.items():  # compile the decoder step now, not at the first datagram
            _step(self.decoder, self.dec_state[g], np.full(t.size, 1.0 / t.size, np.float32))
        self.confirmed = {g: -1 for g in self.tables}
        self.events: list[Event] = []
        self.strokes: list[np.ndarray] = []  # finished strokes since the last wipe, (n, 2) board metres
        self._stroke: list[np.ndarray] = []
        #: every record step, the last hour: (t_sim_s, x_m, y_m, h_m (tip height), mode, in contact)
        self.track: collections.deque = collections.deque(maxlen=int(3600 / (self.dt * self.config.record_every_steps)))
        self._viewer_factory = viewer
        self.viewer = None
        self.steps = 0
        self.t0: float | None = None  # time.monotonic() at the start of run()
        self.slip_s = 0.0  # how far the simulation slipped behind the wall clock, in all
        self.skipped = dict(flagged=0, no_probs=0, unusable=0)
        self.flag_counts: dict[str, int] = {}  # accepted datagrams per quality flag
        self.commands = dict.fromkeys((c.name for c in cmds.Command if c != cmds.Command.NONE), 0)
        self.paused_s = 0.0
        self.link = "waiting"  # waiting (no datagram yet), ok, hold, paused
        self.session: int | None = None
        self._last_rx = 0.0
        self._pause_start = 0.0
        self._saved_state = cmds.State.INIT
        self._queue: list[tuple[int, int, str]] = []  # (step, command, why), in time order
        self._commanded = int(self.state.mode)  # the state once every queued command is applied
        self.stopped_by = ""
        self.wall_s = 0.0

    # ---------------------------------------------------------------- events and commands
    def _event(self, t_s: float, kind: str, value: str, detail: str = "", t_sim_s: float | None = None) -> None:
        ev = Event(round(t_s, 4), round(self.steps * self.dt if t_sim_s is None else t_sim_s, 4), kind, value, detail)
        self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)

    def _sim_step_at(self, t_s: float) -> int:
        """The physics step of wall time ``t_s`` (never one already simulated)."""
        return max(self.steps, int(round((t_s - self.slip_s) / self.dt)))

    def _enqueue(self, t_s: float, command: cmds.Command, why: str) -> None:
        if command == cmds.Command.NONE:
            return
        step = max(self._sim_step_at(t_s), self._queue[-1][0] + 1 if self._queue else 0)  # one per step
        self._queue.append((step, int(command), why))
        self._commanded = int(self.consts.transitions[self._commanded, int(command)])

    # ---------------------------------------------------------------- datagrams
    def _on_message(self, msg: ActionMessage, t_s: float) -> None:
        groups = {}
        for g, table in self.tables.items():
            try:
                p = np.asarray(msg.group(g).probs, np.float32)
            except KeyError:
                p = None
            if p is None or p.shape != table.shape:
                self.skipped["unusable"] += 1
                return
            groups[g] = p
        if msg.session != self.session:
            self._event(t_s, "session", f"{msg.session:08x}", "first sender" if self.session is None
                        else f"sender restarted (was {self.session:08x})")
            self.session = msg.session
        if self.link == "paused":
            self.paused_s += t_s - self._pause_start
            self._event(t_s, "link", "ok", f"datagrams back after {t_s - self._last_rx:.2f} s; resuming "
                        f"{self._saved_state.name}")
            self._enqueue(t_s, _RESTORE[self._saved_state], "resume")
        elif self.link != "ok":
            self._event(t_s, "link", "ok", "first datagram" if self.link == "waiting"
                        else f"datagrams back after {t_s - self._last_rx:.2f} s")
        self.link, self._last_rx = "ok", t_s
        for name in msg.flag_names():
            self.flag_counts[name] = self.flag_counts.get(name, 0) + 1
        if msg.flags & self.config.ignore_mask:
            self.skipped["flagged"] += 1
            return
        if any(p.sum() < 0.5 for p in groups.values()):
            self.skipped["no_probs"] += 1
            return
        emitted = []
        for g, p in groups.items():
            self.dec_state[g], conf = _step(self.decoder, self.dec_state[g], p)
            conf = int(conf)
            if conf != self.confirmed[g] and conf >= 0:
                self.confirmed[g] = conf
                c = cmds.Command(int(self.tables[g][conf]))
                self._event(t_s, "confirm", GROUP_NAMES[g][conf], f"{g} #{msg.sequence} -> {c.name}")
                if c != cmds.Command.NONE:
                    emitted.append((g, GROUP_NAMES[g][conf], c))
        if emitted:
            g, label, c = emitted[0]  # lower first: the lower group's command wins
            self.commands[c.name] += 1
            self._event(t_s, "command", c.name, f"{label} ({g}, datagram #{msg.sequence})")
            self._enqueue(t_s, c, label)

    def _check_link(self, t_s: float) -> None:
        cfg = self.config
        silent = t_s - self._last_rx
        if self.link == "ok" and silent >= cfg.hold_s:
            self.link = "hold"
            self._event(self._last_rx + cfg.hold_s, "link", "hold", f"no datagram for {cfg.hold_s:g} s: holding "
                        f"{cmds.State(self._commanded).name}")
        if self.link == "hold" and silent >= cfg.pause_s:
            self.link, self._pause_start = "paused", self._last_rx + cfg.pause_s
            self._saved_state = cmds.State(self._commanded)
            self._event(self._pause_start, "link", "paused", f"no datagram for {cfg.pause_s:g} s: PAUSE "
                        f"(was {self._saved_state.name})")
            self._enqueue(self._pause_start, cmds.Command.PAUSE, "link silent")

    # ---------------------------------------------------------------- physics
    def _advance(self, t_s: float) -> None:
        """Step the physics up to wall time ``t_s`` (the simulation slips if it is behind by > max_lag_s)."""
        m, d, ids, rec = self.model, self.data, self.ids, int(self.config.record_every_steps)
        target = int((t_s - self.slip_s) / self.dt)
        lag = (target - self.steps) * self.dt
        if lag > self.config.max_lag_s:
            self.slip_s += lag - self.config.max_lag_s
            target = int((t_s - self.slip_s) / self.dt)
        while self.steps < target:
            cmd, why = cmds.Command.NONE, ""
            if self._queue and self._queue[0][0] <= self.steps:
                _, cmd, why = self._queue.pop(0)
            mujoco.mj_step1(m, d)
            mode = int(self.state.mode)
            obs = control.observe(m, d, ids["mount_site"])
            u, self.state = control.controller_step(self.consts, self.state, int(cmd), obs)
            d.ctrl[:] = u
            t_sim = self.steps * self.dt
            if int(self.state.mode) != mode:
                self._event(t_sim + self.slip_s, "state", cmds.State(int(self.state.mode)).name,
                            f"{cmds.Command(cmd).name} ({why})", t_sim)
            if bool(self.state.wiped):
                self.strokes, self._stroke = [], []
                self._event(t_sim + self.slip_s, "ink", "wiped", "PEN_UP wiped the board", t_sim)
            mujoco.mj_step2(m, d)
            self.steps += 1
            if self.steps % rec == 0:
                touching, _ = scene.pen_board_contact(m, d, ids)
                p = scene.board_from_world(d.site_xpos[ids["tip_site"]], self.scene_cfg)
                self.track.append((self.steps * self.dt, p[0], p[1], p[2], int(self.state.mode), touching))
                if touching:
                    self._stroke.append(p[:2])
                elif self._stroke:
                    self.strokes.append(np.array(self._stroke))
                    self._stroke = []

    def ink(self) -> list[np.ndarray]:
        """The strokes on the board now, ``(n_i, 2)`` board metres, in time order."""
        return self.strokes + ([np.array(self._stroke)] if self._stroke else [])

    # ---------------------------------------------------------------- the loop
    def run(self, duration_s: float | None = None, stop=None) -> dict:
        """Serve until ``duration_s`` (wall seconds) pass, ``stop`` (a ``threading.Event``) is set, the
        viewer closes, or Ctrl-C; returns :meth:`summary`."""
        cfg = self.config
        if self._viewer_factory is not None and self.viewer is None:
            self.viewer = self._viewer_factory(self.model, self.data)
        self.t0 = t0 = time.monotonic()
        self.stopped_by = "stop"
        self._event(0.0, "state", cmds.State(int(self.state.mode)).name, "start")
        try:
            while True:
                interrupts.checkpoint()
                now = time.monotonic() - t0
                if duration_s is not None and now >= duration_s:
                    self._check_link(duration_s)
                    self._advance(duration_s)
                    self.stopped_by = f"--duration {duration_s:g} s"
                    break
                if stop is not None and stop.is_set():
                    break
                self._check_link(now)
                self._advance(now)
                if self.viewer is not None:
                    if not self.viewer.is_running():
                        self.stopped_by = "viewer closed"
                        break
                    self.viewer.sync()
                deadline = t0 + (np.floor(now / cfg.loop_period_s) + 1) * cfg.loop_period_s
                if duration_s is not None:
                    deadline = min(deadline, t0 + duration_s)
                while (left := deadline - time.monotonic()) > 0:
                    msg = self.rx.receive(timeout_s=left)
                    if msg is None:
                        break
                    self._on_message(msg, time.monotonic() - t0)
        except KeyboardInterrupt:
            self.stopped_by = "Ctrl-C"
        finally:
            end = time.monotonic() - t0
            if self.link == "paused":
                self.paused_s += end - self._pause_start
                self._pause_start = end
            if self.viewer is not None:
                self.viewer.close()
                self.viewer = None
        self.wall_s = end
        return self.summary()

    def summary(self) -> dict:
        c = self.rx.counts
        strokes = self.ink()
        length = float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in strokes if len(s) > 1))
        states = [e.value for e in self.events if e.kind == "state"]
        return dict(stopped_by=self.stopped_by, wall_s=round(self.wall_s, 3),
                    sim_s=round(self.steps * self.dt, 3), slip_s=round(self.slip_s, 4),
                    datagrams=dict(received=c["received"], accepted=c["accepted"], sessions=c["sessions"],
                                   dropped={r: c[r] for r in DROP_REASONS}, not_decoded=dict(self.skipped),
                                   flags=dict(self.flag_counts)),
                    commands={k: v for k, v in self.commands.items() if v}, states=states,
                    confirmed=sum(e.kind == "confirm" for e in self.events),
                    paused_s=round(self.paused_s, 3), ink_length_m=round(length, 5), strokes=len(strokes),
                    final_state=cmds.State(int(self.state.mode)).name)


def format_summary(s: dict) -> str:
    """The summary as the lines ``humar robot`` prints at exit."""
    d = s["datagrams"]
    dropped = ", ".join(f"{v} {k}" for k, v in d["dropped"].items() if v) or "none"
    skipped = ", ".join(f"{v} {k}" for k, v in d["not_decoded"].items() if v) or "none"
    cmd = ", ".join(f"{k} {v}" for k, v in s["commands"].items()) or "none"
    states = s["states"] if len(s["states"]) <= 12 else [f"({len(s['states']) - 10} more)"] + s["states"][-10:]
    return (f"stopped ({s['stopped_by']}) after {s['wall_s']:.1f} s (simulated {s['sim_s']:.1f} s, slipped "
            f"{s['slip_s']:.3f} s)\n  datagrams: received {d['received']}, accepted {d['accepted']} from "
            f"{d['sessions']} session(s); dropped {dropped}; not decoded {skipped}; flagged "
            f"{', '.join(f'{v} {k}' for k, v in d['flags'].items()) or 'none'}\n"
            f"  {s['confirmed']} confirmations, commands: {cmd}; states {' > '.join(states)}\n"
            f"  paused (silent sender) {s['paused_s']:.2f} s; ink {s['ink_length_m'] * 1e3:.1f} mm in "
            f"{s['strokes']} stroke(s); final state {s['final_state']}")


def write_outputs(server: RobotServer, log=None, trace=None, png=None) -> None:
    """The event log (CSV), the ink trace (``.json``: ``{"frame", "units", "strokes": [[[x, y], ...]]}``;
    ``.csv``: ``stroke,x_m,y_m`` rows) and a PNG of the board, all renamed into place together."""
    import csv
    import json

    from humar_jax.safe_io import staged

    strokes = server.ink()
    with staged(log, trace, png) as (t_log, t_trace, t_png):
        if t_log is not None:
            with open(t_log, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(Event._fields)
                w.writerows(server.events)
        if t_trace is not None and Path(trace).suffix.lower() == ".csv":
            with open(t_trace, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(["stroke", "x_m", "y_m"])
                w.writerows([i, f"{x:.6f}", f"{y:.6f}"] for i, s in enumerate(strokes) for x, y in s)
        elif t_trace is not None:
            with open(t_trace, "w", encoding="utf-8") as fh:
                json.dump(dict(frame="board (x right, y forward, origin at the surface centre)", units="m",
                               summary=server.summary(), strokes=[np.round(s, 6).tolist() for s in strokes]), fh)
        if t_png is not None:
            _plot_board(strokes, server.scene_cfg, server.control_cfg, t_png)


def _plot_board(strokes, scene_cfg, control_cfg, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    W, H = scene_cfg.size_board_m
    x0, x1, y0, y1 = control_cfg.workspace_board_m
    fig, ax = plt.subplots(figsize=(6, 6 * H / W))
    ax.add_patch(plt.Rectangle((-W / 2, -H / 2), W, H, fc="white", ec="0.3"))
    ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fc="none", ec="0.7", ls="--", label="workspace"))
    for s in strokes:
        ax.plot(s[:, 0], s[:, 1], "-", color="navy", lw=1.5)
    ax.set_xlim(-W / 2 - 0.01, W / 2 + 0.01)
    ax.set_ylim(-H / 2 - 0.01, H / 2 + 0.01)
    ax.set_aspect("equal")
    ax.set_xlabel("board x, right (m)")
    ax.set_ylabel("board y, forward (m)")
    ax.set_title(f"ink: {len(strokes)} stroke(s)")
    fig.savefig(path, dpi=100)
    plt.close(fig)
