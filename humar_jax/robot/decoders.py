"""Command decoders: per-frame class probabilities -> a confirmed label, pure and jittable.

A recogniser frame (10 Hz) gives a probability vector ``probs (C,)`` over one label group's ``C``
classes. A decoder keeps a small state and confirms a label when the evidence is strong enough; the
robot acts on a *new* confirmation (:mod:`humar_jax.robot.trials` turns confirmations into commands).
Every decoder has the same interface, dispatched on the type of its config:

* ``init(config, num_classes) -> state``: the empty state (a pytree of arrays).
* ``step(config, state, probs (C,)) -> (state, confirmed)``: ``confirmed`` is an int32 scalar, the
  class index now confirmed (``-1`` = none yet). Pure: ``jit``, ``vmap`` (over worlds, or over a
  batch of configs whose traced fields are arrays) and ``lax.scan`` (over frames) all apply.
* :func:`decode` scans a whole ``(T, C)`` sequence.

Configs are frozen dataclasses and pytrees: fields that decide shapes or are tables (the vote
buffer's length, the frame rate, the HMM's class prior) are static, thresholds are traced, so a
parameter sweep can ``vmap`` over thresholds without recompiling. Validation raises
:class:`~humar_jax.errors.ConfigError` for concrete values (it is skipped for traced ones).

Decoders:

* :class:`VoteConfig` -- the paper's vote buffer (Li et al.: "a 2-second temporal buffer, confirming
  an action when its label occupies more than 50 % of the buffered frames"), on the argmax label,
  wrapping :mod:`humar_jax.recognition.vote` (one implementation shared with the fused pipeline).
  After a clean step change it confirms after ``floor(threshold * N) + 1`` frames of the new label
  (``N = buffer_s * frame_rate_hz``): 11 frames, 1.0 s after the first, for 2 s / 50 %.
* :class:`CusumConfig` -- a CUSUM (a sequential probability-ratio test restarted at zero) per class
  on the clipped log-probability ratio of the class against its strongest rival, with hysteresis
  and a refractory period::

      e_c = clip(log p_c - log max_{j != c} p_j, -evidence_clip_nats, +evidence_clip_nats)
      S_c <- max(0, S_c + e_c - drift_nats)

  A class ``c`` other than the confirmed one is confirmed when ``S_c >= threshold_nats`` and at
  least ``refractory_s`` passed since the last confirmation; then every score is reset to 0 (the
  scores keep accumulating during the refractory time). Scores are capped at ``threshold_nats``
  (bounded state). Since one frame adds at most ``evidence_clip_nats``, a run of fewer than
  ``ceil(threshold_nats / evidence_clip_nats)`` frames can never be confirmed (a single-frame glitch
  never is when ``evidence_clip_nats < threshold_nats``), and a clean step change with confident
  frames is confirmed after exactly that many frames; a wrong frame inside a run costs it up to
  ``evidence_clip_nats`` back, instead of a vote, so isolated errors only delay it.
* :class:`HmmConfig` -- an HMM forward filter in the hybrid HMM / neural-net style (Bourlard and
  Morgan: a classifier's posterior divided by the class prior is a likelihood up to a factor that
  does not depend on the class). The hidden state is the class the person is showing, a sticky
  Markov chain: per frame it stays with probability ``1 - q`` and switches with probability ``q``,
  uniformly to one of the ``C - 1`` others, ``q = switch_rate_per_s / frame_rate_hz``. The emission
  of a frame is the recogniser's own probability as a scaled likelihood, floored and tempered::

      log A_jc = log(1 - q) if j == c else log(q / (C - 1))
      log e_c  = temperature * (log max(p_c, prob_floor) - log prior_c)
      l_c     <- logsumexp_j(l_j + log A_jc) + log e_c,   then   l <- l - logsumexp(l)

  ``l = log P(class | frames so far)``, the normalised forward posterior, kept in logs and
  renormalised every frame (so it neither underflows nor overflows in float32 on sequences of any
  length; it is bounded below by about ``log(q / (C - 1)) - temperature x log(1 / prob_floor)``).
  It starts uniform; the class prior is uniform unless ``class_prior`` is given. A class ``c``
  other than the confirmed one is confirmed when ``P(c) >= threshold`` and at least
  ``refractory_s`` passed since the last confirmation (the posterior is *not* reset: it is the
  filter's belief, not a score); the refractory time keeps a flicker from confirming twice (away
  and back). It assumes what a hybrid HMM assumes: frames independent given the class (false for a
  recogniser whose 2 s windows overlap; ``temperature < 1`` discounts the repeated evidence and the
  recogniser's over-confidence), and a sticky chain with one switch rate and no preferred
  successor. It uses only the probabilities it is fed and its own parameters: no confusion matrix
  (in particular not the one :mod:`humar_jax.robot.trials` draws its recognition errors from; that
  would be an inverse crime).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.errors import ConfigError
from humar_jax.recognition import vote as _vote


def _concrete(v) -> bool:
    return isinstance(v, (int, float, np.number)) or (isinstance(v, np.ndarray) and v.ndim == 0)


def _static(default):
    return dataclasses.field(default=default, metadata={"static": True})


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class VoteConfig:
    """The paper's vote buffer. ``buffer_s`` (static): its length in seconds (``buffer_frames =
    round(buffer_s * frame_rate_hz)`` frames); ``threshold`` (traced, a fraction in ``[0, 1)``): a
    label is confirmed when its count exceeds ``threshold x buffer_frames``; ``frame_rate_hz``
    (static): the recogniser's rate."""

    threshold: float = 0.5
    buffer_s: float = _static(2.0)
    frame_rate_hz: float = _static(10.0)

    def __post_init__(self):
        if not (self.frame_rate_hz > 0 and self.buffer_s > 0):
            raise ConfigError(f"VoteConfig: buffer_s and frame_rate_hz must be > 0, got {self.buffer_s} s, "
                              f"{self.frame_rate_hz} Hz")
        if self.buffer_frames < 1:
            raise ConfigError(f"VoteConfig: buffer_s = {self.buffer_s} s holds no frame at {self.frame_rate_hz} Hz")
        if _concrete(self.threshold) and not 0.0 <= float(self.threshold) < 1.0:
            raise ConfigError(f"VoteConfig.threshold is a fraction in [0, 1), got {self.threshold} "
                              "(write 0.5 for the paper's 50 %)")

    @property
    def buffer_frames(self) -> int:
        return int(round(self.buffer_s * self.frame_rate_hz))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CusumConfig:
    """Per-class CUSUM on clipped log-probability ratios (module docstring); all traced but the rate.
    ``threshold_nats``: the score that confirms (> 0); ``evidence_clip_nats``: the most one frame can
    add or take (> 0); ``drift_nats``: subtracted every frame (>= 0; makes old evidence leak away);
    ``refractory_s``: the least time between two confirmations (>= 0); ``prob_floor``: probabilities
    are floored at this before the log (> 0); ``frame_rate_hz`` (static)."""

    threshold_nats: float = 5.0
    evidence_clip_nats: float = 2.0
    drift_nats: float = 0.0
    refractory_s: float = 0.5
    prob_floor: float = 1e-6
    frame_rate_hz: float = _static(10.0)

    def __post_init__(self):
        if not self.frame_rate_hz > 0:
            raise ConfigError(f"CusumConfig.frame_rate_hz must be > 0, got {self.frame_rate_hz}")
        for name, lo, strict in (("threshold_nats", 0.0, True), ("evidence_clip_nats", 0.0, True),
                                 ("drift_nats", 0.0, False), ("refractory_s", 0.0, False), ("prob_floor", 0.0, True)):
            v = getattr(self, name)
            if _concrete(v) and not (float(v) > lo if strict else float(v) >= lo):
                raise ConfigError(f"CusumConfig.{name} must be {'>' if strict else '>='} {lo}, got {v}")
        if _concrete(self.prob_floor) and float(self.prob_floor) >= 0.1:
            raise ConfigError(f"CusumConfig.prob_floor must be a small probability (< 0.1), got {self.prob_floor}")

    def frames_to_confirm(self) -> int:
        """Frames of confident evidence (each adding the clip) that confirm a class from a zero score."""
        return max(1, math.ceil(float(self.threshold_nats) / float(self.evidence_clip_nats) - 1e-9))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CusumState:
    """``scores (C,)`` float32 CUSUM scores (nats); ``confirmed ()`` int32 (-1 = none yet);
    ``since_confirm_s ()`` float32, time since the last confirmation (capped at 1e4 s)."""

    scores: jax.Array
    confirmed: jax.Array
    since_confirm_s: jax.Array


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class HmmConfig:
    """HMM forward filter on scaled likelihoods (module docstring); all traced but the class prior
    and the rate. ``threshold``: the posterior that confirms (in ``(0, 1)``); ``switch_rate_per_s``:
    the chain's expected switches per second (> 0, at most half a switch per frame:
    ``switch_rate_per_s / frame_rate_hz <= 0.5``); ``temperature``: the exponent of the scaled
    likelihood (> 0; 1 = the recogniser taken at its word); ``refractory_s``: the least time between
    two confirmations (>= 0); ``prob_floor``: probabilities are floored at this (> 0, < 0.1);
    ``class_prior`` (static): the recogniser's training class frequencies, ``C`` positive numbers
    (normalised here), or ``None`` for uniform; ``frame_rate_hz`` (static). The defaults are the
    HMM setting ``experiments/decoder_sweep.py`` recommends (``docs/robot.md``)."""

    threshold: float = 0.99
    switch_rate_per_s: float = 1.0
    temperature: float = 1.0
    refractory_s: float = 0.5
    prob_floor: float = 0.06
    class_prior: tuple | None = _static(None)
    frame_rate_hz: float = _static(10.0)

    def __post_init__(self):
        if not self.frame_rate_hz > 0:
            raise ConfigError(f"HmmConfig.frame_rate_hz must be > 0, got {self.frame_rate_hz}")
        for name, lo, strict in (("switch_rate_per_s", 0.0, True), ("temperature", 0.0, True),
                                 ("refractory_s", 0.0, False), ("prob_floor", 0.0, True)):
            v = getattr(self, name)
            if _concrete(v) and not (float(v) > lo if strict else float(v) >= lo):
                raise ConfigError(f"HmmConfig.{name} must be {'>' if strict else '>='} {lo}, got {v}")
        if _concrete(self.threshold) and not 0.0 < float(self.threshold) < 1.0:
            raise ConfigError(f"HmmConfig.threshold is a posterior probability in (0, 1), got {self.threshold}")
        if _concrete(self.switch_rate_per_s) and float(self.switch_rate_per_s) / self.frame_rate_hz > 0.5:
            raise ConfigError(f"HmmConfig.switch_rate_per_s = {self.switch_rate_per_s} is more than half a switch per "
                              f"frame at {self.frame_rate_hz} Hz; the chain would not be sticky")
        if _concrete(self.prob_floor) and float(self.prob_floor) >= 0.1:
            raise ConfigError(f"HmmConfig.prob_floor must be a small probability (< 0.1), got {self.prob_floor}")
        if self.class_prior is not None:
            prior = np.asarray(self.class_prior, float)
            if prior.ndim != 1 or prior.size < 2 or not np.all(np.isfinite(prior)) or prior.min() <= 0:
                raise ConfigError(f"HmmConfig.class_prior must be >= 2 positive numbers (or None), got {self.class_prior}")
            object.__setattr__(self, "class_prior", tuple(float(x) for x in prior / prior.sum()))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class HmmState:
    """``log_post (C,)`` float32 log posterior of the class (normalised); ``confirmed ()`` int32
    (-1 = none yet); ``since_confirm_s ()`` float32, time since the last confirmation (capped at 1e4 s)."""

    log_post: jax.Array
    confirmed: jax.Array
    since_confirm_s: jax.Array


def _check_classes(num_classes: int):
    if int(num_classes) < 2:
        raise ConfigError(f"a decoder needs >= 2 classes, got {num_classes}")


def init(config, num_classes: int):
    """The empty decoder state of ``config`` (:class:`VoteConfig`, :class:`CusumConfig` or
    :class:`HmmConfig`) for ``num_classes`` classes: nothing confirmed, an empty buffer / zero
    scores / a uniform posterior."""
    _check_classes(num_classes)
    if isinstance(config, VoteConfig):
        return _vote.vote_init(config.buffer_frames)
    if isinstance(config, CusumConfig):
        return CusumState(scores=jnp.zeros(int(num_classes), jnp.float32), confirmed=jnp.int32(-1),
                          since_confirm_s=jnp.float32(1e4))
    if isinstance(config, HmmConfig):
        if config.class_prior is not None and len(config.class_prior) != int(num_classes):
            raise ConfigError(f"HmmConfig.class_prior holds {len(config.class_prior)} classes, the decoder {num_classes}")
        return HmmState(log_post=jnp.full(int(num_classes), -math.log(int(num_classes)), jnp.float32),
                        confirmed=jnp.int32(-1), since_confirm_s=jnp.float32(1e4))
    raise ConfigError(f"unknown decoder config {type(config).__name__}; use {_NAMES}")


def step(config, state, probs):
    """One recogniser frame: ``probs (C,)`` -> ``(state, confirmed)`` (int32 scalar, -1 = none yet)."""
    probs = jnp.asarray(probs, jnp.float32)
    if probs.ndim != 1:
        raise ConfigError(f"decoders.step takes one frame's probabilities (C,), got shape {probs.shape}; "
                          "vmap it over worlds")
    if isinstance(config, VoteConfig):
        label = jnp.argmax(probs).astype(jnp.int32)
        state = _vote.vote_step(state, label, probs.shape[0], config.threshold)
        return state, state.confirmed
    if isinstance(config, CusumConfig):
        return _cusum_step(config, state, probs)
    if isinstance(config, HmmConfig):
        return _hmm_step(config, state, probs)
    raise ConfigError(f"unknown decoder config {type(config).__name__}; use {_NAMES}")


def cusum_evidence(probs, prob_floor, clip_nats):
    """``(..., C)`` clipped log-ratio of each class against its strongest rival (nats)."""
    logp = jnp.log(jnp.maximum(probs, prob_floor))
    C = probs.shape[-1]
    # the strongest rival of c: the top class, or the runner-up for the top class itself
    top2 = jax.lax.top_k(logp, 2)[0]
    is_top = jnp.arange(C) == jnp.argmax(logp, axis=-1)[..., None]
    rival = jnp.where(is_top, top2[..., 1:2], top2[..., 0:1])
    return jnp.clip(logp - rival, -clip_nats, clip_nats)


def _cusum_step(cfg: CusumConfig, s: CusumState, probs):
    C = probs.shape[0]
    e = cusum_evidence(probs, cfg.prob_floor, cfg.evidence_clip_nats)
    raw = jnp.maximum(0.0, s.scores + e - cfg.drift_nats)
    since = jnp.minimum(s.since_confirm_s + 1.0 / cfg.frame_rate_hz, 1e4)
    cand = (raw >= cfg.threshold_nats) & (jnp.arange(C) != s.confirmed)
    fire = jnp.any(cand) & (since >= cfg.refractory_s - 1e-6)
    best = jnp.argmax(jnp.where(cand, raw, -jnp.inf)).astype(jnp.int32)
    confirmed = jnp.where(fire, best, s.confirmed)
    scores = jnp.where(fire, 0.0, jnp.minimum(raw, cfg.threshold_nats))
    new = CusumState(scores=scores.astype(jnp.float32), confirmed=confirmed.astype(jnp.int32),
                     since_confirm_s=jnp.where(fire, 0.0, since).astype(jnp.float32))
    return new, new.confirmed


def hmm_log_emission(probs, temperature, prob_floor, class_prior=None):
    """``(..., C)`` log scaled likelihoods ``temperature x (log max(p, floor) - log prior)``."""
    logp = jnp.log(jnp.maximum(probs, prob_floor))
    if class_prior is not None:
        logp = logp - jnp.log(jnp.asarray(class_prior, jnp.float32))
    return temperature * logp


def _hmm_filter(cfg: HmmConfig, log_post, probs):
    """One forward step: the previous log posterior ``(C,)`` -> the new one (module docstring)."""
    C = probs.shape[0]
    q = cfg.switch_rate_per_s / cfg.frame_rate_hz
    log_a = jnp.where(jnp.eye(C, dtype=bool), jnp.log1p(-q), jnp.log(q / (C - 1)))  # rows: from, columns: to
    u = jax.nn.logsumexp(log_post[:, None] + log_a, axis=0) + hmm_log_emission(probs, cfg.temperature, cfg.prob_floor,
                                                                                  cfg.class_prior)
    return (u - jax.nn.logsumexp(u)).astype(jnp.float32)


def _hmm_step(cfg: HmmConfig, s: HmmState, probs):
    C = probs.shape[0]
    log_post = _hmm_filter(cfg, s.log_post, probs)
    since = jnp.minimum(s.since_confirm_s + 1.0 / cfg.frame_rate_hz, 1e4)
    cand = (log_post >= jnp.log(cfg.threshold)) & (jnp.arange(C) != s.confirmed)
    fire = jnp.any(cand) & (since >= cfg.refractory_s - 1e-6)
    best = jnp.argmax(jnp.where(cand, log_post, -jnp.inf)).astype(jnp.int32)
    new = HmmState(log_post=log_post, confirmed=jnp.where(fire, best, s.confirmed).astype(jnp.int32),
                   since_confirm_s=jnp.where(fire, 0.0, since).astype(jnp.float32))
    return new, new.confirmed


def hmm_log_posterior(config: HmmConfig, probs):
    """``(T, C)`` float32 forward log posteriors of a sequence ``probs (T, C)`` from a uniform start
    (what :class:`HmmConfig`'s decoder thresholds). Jittable."""
    probs = jnp.asarray(probs, jnp.float32)
    if probs.ndim != 2:
        raise ConfigError(f"hmm_log_posterior takes probs (T, C), got shape {probs.shape}")

    def body(lp, p):
        lp = _hmm_filter(config, lp, p)
        return lp, lp

    _, out = jax.lax.scan(body, init(config, probs.shape[1]).log_post, probs)
    return out


def decode(config, probs):
    """Confirmed labels ``(T,)`` int32 of a probability sequence ``probs (T, C)`` (a scan of
    :func:`step` from :func:`init`); ``vmap`` it for ``(W, T, C)``. Jittable (``config`` a pytree)."""
    probs = jnp.asarray(probs, jnp.float32)
    if probs.ndim != 2:
        raise ConfigError(f"decode takes probs (T, C), got shape {probs.shape}; vmap it over worlds")

    def body(s, p):
        return step(config, s, p)

    _, out = jax.lax.scan(body, init(config, probs.shape[1]), probs)
    return out


#: Decoder names (for the experiments' command lines) -> config class.
DECODERS = {"vote": VoteConfig, "cusum": CusumConfig, "hmm": HmmConfig}
_NAMES = "VoteConfig, CusumConfig or HmmConfig"


def paper_vote_config(frame_rate_hz: float = 10.0) -> VoteConfig:
    """The paper's setting: 2 s buffer, a label confirmed above 50 %."""
    return VoteConfig(threshold=0.5, buffer_s=2.0, frame_rate_hz=frame_rate_hz)
