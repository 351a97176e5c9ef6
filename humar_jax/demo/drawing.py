"""The robot in the demo: per-frame label probabilities (10 Hz) -> commands by two decoders (the
paper's vote buffer and the CUSUM decoder, :mod:`humar_jax.robot.decoders`) -> the KUKA pen in C
MuJoCo (:func:`humar_jax.robot.rollouts.rollout`), for the recognised labels and for the true
labels (what a perfect recogniser would have the robot draw); command latencies per cue, spurious
commands and the square's closure per run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humar_jax.demo.config import RECOGNISER_RATE_HZ, Script

#: The two decoders: the paper's (2 s buffer, 50 %) and the CUSUM that docs/robot.md recommends.
DECODERS = ("vote", "cusum")
DECODER_TITLES = {"vote": "paper's vote buffer (2 s, 50 %)", "cusum": "CUSUM (h = 8 nats, clip 2)"}
#: The label streams the decoders read: the recogniser's, and the generator's truth.
SOURCES = ("recognised", "true")
#: Short names of the commands (figures, GIF captions).
SHORT = {"NONE": "", "PEN_DOWN": "DOWN", "PEN_UP": "UP", "RIGHT": "R", "LEFT": "L", "FORWARD": "F",
         "BACKWARD": "B", "PAUSE": "P"}


def decoder_config(name: str):
    from humar_jax.robot import decoders as D

    if name == "vote":
        return D.paper_vote_config(RECOGNISER_RATE_HZ)
    return D.CusumConfig(threshold_nats=8.0, evidence_clip_nats=2.0, frame_rate_hz=RECOGNISER_RATE_HZ)


def run_key(source: str, decoder: str) -> str:
    return f"{source}/{decoder}"


def probabilities_10hz(labels: dict, decimation: int) -> dict:
    """Per source and group ``(F, C)`` probabilities at the recogniser's rate: the recogniser's own
    (its frames are every ``decimation``-th camera frame; the fused step holds them in between) and
    the truth as near-one-hot vectors (1e-3 spread over the classes: finite log-ratios)."""
    res = {"recognised": {}, "true": {}}
    for g, r in labels.items():
        p = r["probs"][::decimation]
        C = p.shape[1]
        res["recognised"][g] = np.where(np.isfinite(p), p, 1.0 / C).astype(np.float32)
        res["true"][g] = (0.999 * np.eye(C)[r["true"][::decimation]] + 1e-3 / C).astype(np.float32)
    return res


def decode_all(probs: dict) -> dict:
    """``{run key: (F,) int32 commands}`` for every source x decoder (:func:`humar_jax.robot.trials.decode_batch`)."""
    from humar_jax.robot import trials as TR

    tl, tu = TR.command_tables()
    out = {}
    for d in DECODERS:
        cfg = decoder_config(d)
        lo = np.stack([probs[s]["lower"] for s in SOURCES])
        up = np.stack([probs[s]["upper"] for s in SOURCES])
        c = np.asarray(TR.decode_batch(cfg, cfg, lo, up, tl, tu))
        for i, s in enumerate(SOURCES):
            out[run_key(s, d)] = c[i].astype(np.int32)
    return out


@dataclass(frozen=True)
class Drawing:
    """``commands``: run key -> ``(F,)`` commands at 10 Hz; ``result``: the
    :class:`~humar_jax.robot.rollouts.RolloutResult` of all runs (world ``i`` = ``keys[i]``);
    ``metrics``: run key -> latencies, spurious commands, square closure."""

    keys: tuple[str, ...]
    commands: dict
    result: object
    metrics: dict
    setup: object


def simulate(script: Script, commands: dict) -> tuple[object, object]:
    """Every run in C MuJoCo, one world per run, the pen starting above the square's first corner."""
    from humar_jax.robot import control
    from humar_jax.robot import rollouts as RO

    setup = RO.prepare(control_cfg=control.ControlConfig(speed_m_s=script.speed_m_s),
                       config=RO.RolloutConfig(frame_rate_hz=RECOGNISER_RATE_HZ, p_start_board_m=script.start_board_m))
    keys = tuple(commands)
    return RO.rollout(np.stack([commands[k] for k in keys]), "c", setup=setup), setup


def _not_drawn_reason(c: np.ndarray) -> str:
    from humar_jax.robot.commands import Command

    f0 = 0
    downs = np.flatnonzero(c == Command.PEN_DOWN)
    for cmd in (Command.RIGHT, Command.FORWARD, Command.LEFT, Command.BACKWARD, Command.PAUSE):
        hit = np.flatnonzero(c[f0:] == cmd)
        if hit.size == 0:
            return f"no {cmd.name} after the previous side's command"
        if cmd == Command.RIGHT and not (downs < f0 + hit[0]).any():
            return "no PEN_DOWN before RIGHT"
        f0 += int(hit[0])
    return "a PEN_UP while drawing"


def metrics(script: Script, commands: dict, result, keys) -> dict:
    """Per run: the emitted commands (time, name); per commanding cue the latency from its onset to
    the first emission of its command at or after the onset (s; ``None`` = never sent), and whether
    that came only after the cue had ended (``late``: the short cues of a short session end before a
    2 s window and vote can follow); ``spurious`` = emitted commands that answer no cue (wrong or
    repeated); the square's closure / corner error (:func:`humar_jax.robot.rollouts.square_metrics`;
    ``None`` with the reason when the square was not drawn). (:func:`humar_jax.robot.trials.command_metrics`
    counts a late command as missed *and* spurious; with cues this short that reads worse than it is.)"""
    from humar_jax.robot import rollouts as RO
    from humar_jax.robot import trials as TR
    from humar_jax.robot.commands import Command

    c = np.stack([commands[k] for k in keys])
    sq = RO.square_metrics(result, c, script.side_m, RECOGNISER_RATE_HZ)
    want = TR.cue_commands(script.cues)
    on = np.round(np.r_[0.0, np.cumsum([q.duration_s for q in script.cues])] * RECOGNISER_RATE_HZ).astype(int)
    out = {}
    for w, k in enumerate(keys):
        sent = np.flatnonzero(c[w] != Command.NONE)
        lat, late, matched = {}, 0, set()
        for i, q in enumerate(script.cues):
            if want[i] == Command.NONE:
                continue
            label = q.lower if want[i] in (Command.PEN_DOWN, Command.PEN_UP) else q.upper
            name = f"{label} -> {Command(int(want[i])).name}"
            hit = np.flatnonzero(c[w, on[i]:] == want[i])
            if hit.size == 0:
                lat[name] = None
                continue
            lat[name] = float(hit[0] / RECOGNISER_RATE_HZ)
            late += int(on[i] + hit[0] >= on[i + 1])
            matched.add(int(on[i] + hit[0]))
        vals = [v for v in lat.values() if v is not None]
        closure, corner = float(sq["closure_m"][w]), float(sq["corner_m"][w])
        out[k] = {"emitted": [{"t_s": round(f / RECOGNISER_RATE_HZ, 2), "command": Command(int(c[w, f])).name}
                              for f in sent],
                  "latency_s": lat, "median_latency_s": float(np.median(vals)) if vals else None,
                  "never_sent": sum(v is None for v in lat.values()), "late": late,
                  "spurious": int(sent.size - len(matched)),
                  "square_drawn": bool(np.isfinite(closure)),
                  "closure_mm": closure * 1e3 if np.isfinite(closure) else None,
                  "corner_mm": corner * 1e3 if np.isfinite(corner) else None,
                  "not_drawn_because": None if np.isfinite(closure) else _not_drawn_reason(c[w])}
    return out


def run(script: Script, labels: dict, decimation: int) -> Drawing:
    commands = decode_all(probabilities_10hz(labels, decimation))
    result, setup = simulate(script, commands)
    keys = tuple(commands)
    return Drawing(keys, commands, result, metrics(script, commands, result, keys), setup)


def all_ink(result, w: int) -> list[np.ndarray]:
    """World ``w``'s ink strokes, including those a PEN_UP wiped (for the board figure)."""
    from humar_jax.robot import ink

    return ink.ink_strokes(result.p_board_tip_m[w], result.in_contact[w], np.zeros_like(result.wiped[w]))
