"""Simulated drawing trials without physics: a cue protocol -> noisy per-frame probabilities ->
decoders -> robot commands, and the command metrics (latency, spurious commands).

* **Protocol** (:func:`square_protocol`): the paper's square as a cue sequence, each cue asking
  for one lower-body and one upper-body label for ``duration_s``: rest (standing, idle), sitting
  down -> PEN_DOWN, then seated: left arm picking -> RIGHT, come sign two arms -> FORWARD, right arm
  picking -> LEFT, two arms picking -> BACKWARD, stop sign -> PAUSE, then walking -> PEN_UP. The true
  label switches at the cue onset (no reaction time is modelled: latencies are the decoder's own).
* **Recognition errors** (:class:`RecognitionNoise`): per frame and label group, the recognised
  label is drawn from the row of the true label in a confusion matrix (row-normalised counts; the
  experiments use the default recogniser's on HUMAR-S test trials). ``mean_error_burst_frames > 1``
  makes errors come in runs (a two-state Markov chain with the same per-class error rate, the wrong
  label held through a run). A probability vector ``(C,)`` is then drawn from a Dirichlet
  (``concentration_peak`` on the recognised label, ``concentration_other`` on the rest) with its
  largest entry swapped onto the recognised label, so ``argmax(probs)`` is exactly the injected
  label and the confidence carries no extra hint of whether the frame is right.
* **Commands** (:func:`decode_commands`): each group has a decoder (:mod:`humar_jax.robot.decoders`);
  a *new* confirmation (the confirmed label changed) of a mapped label emits its command once, on
  that frame (:class:`~humar_jax.robot.commands.CommandMap`); else ``NONE``. Where both groups emit
  on one frame, the lower group's wins (PEN_DOWN / PEN_UP).
* **Metrics** (:func:`command_metrics`): per cue whose command is not ``NONE``, the latency from
  the cue onset to the first frame emitting that command within the cue (frames / rate; missing ->
  counted in ``missed``); spurious commands = emitted commands that differ from the current cue's,
  per minute of trial.

Label indices inside a group are 0-based: lower ``i`` is label id ``LOWER_LABELS[i]``, upper ``i``
is ``UPPER_LABELS[i]`` (:mod:`humar_jax.synth.actions`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.errors import ConfigError, InputFileError
from humar_jax.robot import commands as cmds
from humar_jax.robot import decoders
from humar_jax.synth.actions import LABEL_NAMES, LOWER_LABELS, UPPER_LABELS

LOWER_NAMES = tuple(LABEL_NAMES[i - 1] for i in LOWER_LABELS)
UPPER_NAMES = tuple(LABEL_NAMES[i - 1] for i in UPPER_LABELS)


@dataclasses.dataclass(frozen=True)
class Cue:
    """One cue: the lower- and upper-body label names asked for, and for how long (s)."""

    lower: str
    upper: str
    duration_s: float

    def __post_init__(self):
        if self.lower not in LOWER_NAMES or self.upper not in UPPER_NAMES:
            raise ConfigError(f"Cue: {self.lower!r} must be a lower-body label ({', '.join(LOWER_NAMES)}) and "
                              f"{self.upper!r} an upper-body one ({', '.join(UPPER_NAMES)})")
        if not self.duration_s > 0:
            raise ConfigError(f"Cue.duration_s must be > 0 s, got {self.duration_s}")


def square_protocol(side_s: float = 3.0, rest_s: float = 2.0, pen_down_s: float = 3.0, stop_s: float = 3.0,
                    pen_up_s: float = 3.0) -> tuple[Cue, ...]:
    """The scripted square (module docstring); each side lasts ``side_s`` (a side is ``speed x side_s``
    long when the commands' latencies are equal)."""
    seated = [("left arm picking", side_s), ("come sign two arms", side_s), ("right arm picking", side_s),
              ("two arms picking", side_s), ("stop sign", stop_s)]
    return (Cue("standing", "idle", rest_s), Cue("sitting down", "idle", pen_down_s),
            *(Cue("sitting", u, d) for u, d in seated), Cue("walking", "idle", pen_up_s))


def command_tables(cmap: cmds.CommandMap | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(C_lower,)`` and ``(C_upper,)`` int32: the command of each group-local class index."""
    cmap = cmds.default_command_map() if cmap is None else cmap
    return (np.array([int(cmap.command_for(i)) for i in LOWER_LABELS], np.int32),
            np.array([int(cmap.command_for(i)) for i in UPPER_LABELS], np.int32))


def cue_commands(protocol, cmap: cmds.CommandMap | None = None) -> np.ndarray:
    """``(n_cues,)`` int32: the command each cue asks for (``NONE`` for a rest cue)."""
    cmap = cmds.default_command_map() if cmap is None else cmap
    out = []
    for c in protocol:
        lo, up = cmap.command_for(c.lower), cmap.command_for(c.upper)
        if lo != cmds.Command.NONE and up != cmds.Command.NONE:
            raise ConfigError(f"cue {c} asks for two commands ({lo.name} and {up.name}); map only one of its labels")
        out.append(int(lo if lo != cmds.Command.NONE else up))
    return np.array(out, np.int32)


def protocol_frames(protocol, frame_rate_hz: float = 10.0):
    """Per-frame ``(lower (F,), upper (F,), cue (F,))`` int32 group-local true labels and cue index,
    and ``onsets (n_cues + 1,)`` frame indices (the last = F)."""
    if not protocol:
        raise ConfigError("the protocol holds no cue")
    n = [int(round(c.duration_s * frame_rate_hz)) for c in protocol]
    onsets = np.r_[0, np.cumsum(n)].astype(np.int64)
    lower = np.repeat([LOWER_NAMES.index(c.lower) for c in protocol], n).astype(np.int32)
    upper = np.repeat([UPPER_NAMES.index(c.upper) for c in protocol], n).astype(np.int32)
    return lower, upper, np.repeat(np.arange(len(protocol)), n).astype(np.int32), onsets


@dataclasses.dataclass(frozen=True)
class RecognitionNoise:
    """``confusion_lower (7, 7)`` and ``confusion_upper (10, 10)``: rows = true class, counts or
    rates (row-normalised here); ``mean_error_burst_frames`` (>= 1): mean run length of wrong frames
    (1 = independent frames); ``concentration_peak`` / ``concentration_other`` (> 0): the Dirichlet
    of the probability vectors (module docstring)."""

    confusion_lower: tuple
    confusion_upper: tuple
    mean_error_burst_frames: float = 1.0
    concentration_peak: float = 10.0
    concentration_other: float = 0.3

    def __post_init__(self):
        for name, C in (("confusion_lower", len(LOWER_LABELS)), ("confusion_upper", len(UPPER_LABELS))):
            m = np.asarray(getattr(self, name), float)
            if m.shape != (C, C) or not np.all(np.isfinite(m)) or m.min() < 0 or np.any(m.sum(1) <= 0):
                raise ConfigError(f"RecognitionNoise.{name} must be a ({C}, {C}) non-negative matrix with no empty "
                                  f"row (rows = true class), got shape {m.shape}")
        if not self.mean_error_burst_frames >= 1:
            raise ConfigError(f"mean_error_burst_frames must be >= 1, got {self.mean_error_burst_frames}")
        if not (self.concentration_peak > 0 and self.concentration_other > 0):
            raise ConfigError("RecognitionNoise concentrations must be > 0")

    def rates(self, group: str) -> np.ndarray:
        m = np.asarray(self.confusion_lower if group == "lower" else self.confusion_upper, float)
        return m / m.sum(1, keepdims=True)


def noise_from_eval_json(path: str | Path, **kw) -> RecognitionNoise:
    """A :class:`RecognitionNoise` with the confusion matrices of a recogniser evaluation JSON
    (``groups.lower.confusion`` / ``groups.upper.confusion``, as ``results/recognition/*.json``)."""
    path = Path(path)
    try:
        g = json.loads(path.read_text())["groups"]
        return RecognitionNoise(tuple(map(tuple, g["lower"]["confusion"])), tuple(map(tuple, g["upper"]["confusion"])),
                                **kw)
    except FileNotFoundError:
        raise InputFileError(f"recogniser evaluation {path} not found; run the recognition evaluation first") from None
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise InputFileError(f"{path} holds no groups.lower/upper.confusion matrices ({exc})") from exc


def _noisy_labels(key, true, rates, burst_frames):
    """``(F,)`` recognised labels for ``true (F,)`` with confusion ``rates (C, C)`` and error runs."""
    C = rates.shape[0]
    err = 1.0 - jnp.diag(rates)
    off = rates * (1.0 - jnp.eye(C))
    off = off / jnp.maximum(off.sum(1, keepdims=True), 1e-12)
    p_start = jnp.clip(err / (burst_frames * jnp.maximum(1.0 - err, 1e-6)), 0.0, 1.0)
    p_stay = 1.0 - 1.0 / burst_frames
    iid = burst_frames <= 1.0

    def body(carry, inp):
        prev_wrong, prev_label, prev_true = carry
        k, y = inp
        k1, k2, k3, k4 = jax.random.split(k, 4)
        fresh = jax.random.categorical(k2, jnp.log(jnp.maximum(rates[y], 1e-30)))
        wrong_new = jax.random.categorical(k3, jnp.log(jnp.maximum(off[y], 1e-30)))
        cont = prev_wrong & (prev_true == y) & (jax.random.uniform(k1) < p_stay)
        start = ~cont & (jax.random.uniform(k4) < p_start[y]) & (err[y] > 0)
        markov = jnp.where(cont, prev_label, jnp.where(start, wrong_new, y))
        lab = jnp.where(iid, fresh, markov).astype(jnp.int32)
        return (lab != y, lab, y), lab

    keys = jax.random.split(key, true.shape[0])
    _, out = jax.lax.scan(body, (jnp.bool_(False), jnp.int32(0), jnp.int32(-1)), (keys, true))
    return out


def _probs_around(key, labels, C, peak, other):
    """``(F, C)`` Dirichlet probabilities whose argmax is ``labels (F,)``."""
    onehot = jax.nn.one_hot(labels, C)
    p = jax.random.dirichlet(key, other + (peak - other) * onehot)
    top = jnp.argmax(p, axis=-1)
    pt, pl = jnp.take_along_axis(p, top[:, None], 1), jnp.take_along_axis(p, labels[:, None], 1)
    swap = jax.nn.one_hot(top, C) * (pl - pt) + onehot * (pt - pl)
    return p + swap


def synthesize_probs(seed: int, n_trials: int, true_labels, noise: RecognitionNoise, group: str):
    """``(n_trials, F, C)`` float32 probabilities and ``(n_trials, F)`` recognised labels for one
    group's ``true_labels (F,)`` (seeded; module docstring)."""
    if group not in ("lower", "upper"):
        raise ConfigError(f"group must be 'lower' or 'upper', got {group!r}")
    rates = jnp.asarray(noise.rates(group), jnp.float32)
    true = jnp.asarray(true_labels, jnp.int32)
    kind = 0 if group == "lower" else 1
    keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), kind), 2 * n_trials).reshape(n_trials, 2, -1)
    return _synth_core(keys, true, rates, jnp.float32(noise.mean_error_burst_frames),
                       jnp.float32(noise.concentration_peak), jnp.float32(noise.concentration_other))


@jax.jit
def _synth_core(keys, true, rates, burst, peak, other):
    C = rates.shape[0]

    def one(k):
        lab = _noisy_labels(k[0], true, rates, burst)
        return _probs_around(k[1], lab, C, peak, other), lab

    return jax.vmap(one)(keys)


def _emit(config, probs, table):
    """``(F,)`` command codes emitted by new confirmations of one group."""
    conf = decoders.decode(config, probs)
    prev = jnp.concatenate([jnp.full((1,), -1, jnp.int32), conf[:-1]])
    new = (conf != prev) & (conf >= 0)
    return jnp.where(new, jnp.asarray(table)[jnp.maximum(conf, 0)], cmds.Command.NONE).astype(jnp.int32)


def decode_commands(config_lower, config_upper, probs_lower, probs_upper, table_lower, table_upper):
    """``(F,)`` int32 commands per frame from ``probs_lower (F, 7)`` and ``probs_upper (F, 10)``
    (module docstring). Pure; ``vmap`` over trials and, with array-valued traced fields, configs."""
    lo = _emit(config_lower, probs_lower, table_lower)
    up = _emit(config_upper, probs_upper, table_upper)
    return jnp.where(lo != cmds.Command.NONE, lo, up)


@jax.jit
def decode_batch(config_lower, config_upper, probs_lower, probs_upper, table_lower, table_upper):
    """:func:`decode_commands` over trials: ``probs_* (W, F, C)`` -> ``(W, F)``."""
    return jax.vmap(decode_commands, (None, None, 0, 0, None, None))(config_lower, config_upper, probs_lower,
                                                                     probs_upper, table_lower, table_upper)


def command_metrics(commands, protocol, frame_rate_hz: float = 10.0, cmap: cmds.CommandMap | None = None) -> dict:
    """Metrics of ``commands (W, F)`` (emitted per frame) against ``protocol``: ``latency_s (W, n)``
    per commanding cue (NaN = missed), ``cue_command (n,)``, ``spurious (W,)`` counts,
    ``spurious_per_min (W,)``, ``missed (W,)`` counts, and the medians over everything."""
    c = np.asarray(commands)
    if c.ndim != 2:
        raise ConfigError(f"command_metrics takes commands (W, F), got shape {c.shape}")
    want = cue_commands(protocol, cmap)
    _, _, cue, onsets = protocol_frames(protocol, frame_rate_hz)
    if c.shape[1] != cue.size:
        raise ConfigError(f"commands hold {c.shape[1]} frames, the protocol {cue.size}")
    active = np.flatnonzero(want != cmds.Command.NONE)
    lat = np.full((c.shape[0], active.size), np.nan)
    for j, i in enumerate(active):
        seg = c[:, onsets[i]:onsets[i + 1]] == want[i]
        hit = seg.any(1)
        lat[hit, j] = np.argmax(seg[hit], axis=1) / frame_rate_hz
    wrong = (c != cmds.Command.NONE) & (c != want[cue][None, :])
    minutes = c.shape[1] / frame_rate_hz / 60.0
    spur = wrong.sum(1)
    return {"latency_s": lat, "cue_command": want[active], "spurious": spur, "spurious_per_min": spur / minutes,
            "missed": np.isnan(lat).sum(1), "median_latency_s": float(np.nanmedian(lat)) if np.isfinite(lat).any()
            else float("nan"), "mean_spurious_per_min": float(np.mean(spur / minutes)),
            "miss_rate": float(np.isnan(lat).mean())}
