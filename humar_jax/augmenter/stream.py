"""Running the augmenter: streaming state, input-rate adaptation, the jitted kernels, the public API.

**Streaming.** The LSTM is causal, so :func:`init_state` + :func:`step` carry every layer's
``(h, c)`` from frame to frame and give exactly the whole-sequence result
(:func:`augment_sequence`). :func:`augment_windowed` reproduces OpenCap's / rt-cosmik's mode (a
fresh network over the last ``window`` frames at every frame).

**Input rate.** A network was trained at its ``aug.training_rate_hz``
(:data:`~humar_jax.augmenter.spec.TRAINING_RATE_HZ` = 60 Hz for OpenCap's installed models; a
checkpoint of :mod:`humar_jax.augmenter.train` records the rate of its TRCs): an LSTM step stands
for ``1 / training_rate_hz`` s. :func:`plan_rate` maps an input rate to a static plan
``(substeps k, stride n)``, choosing among the candidates whose LSTM clock ``rate_hz * k / n``
lies within :data:`~humar_jax.augmenter.spec.RATE_FACTOR_RANGE` (0.8-2 x the training rate) the one
nearest the training rate in ratio. At 60 Hz that gives (``docs/augmenter.md`` has the table,
checked against this code by the tests):

* below 48 Hz (0.8 x 60), ``k > 1`` LSTM **sub-steps** per input frame (6 at 10 Hz, 3 at 24 Hz =
  72 Hz, 2 at 25-47 Hz), fed with inputs interpolated linearly from the part's previous valid
  frame to the current one at fractions ``1/k, 2/k, ..., 1``; the last sub-step sees exactly the
  current frame and gives the frame's markers. The first valid frame of a stream (no previous
  frame) is held for its ``k`` sub-steps;
* from 48 Hz up to (not including) 96 Hz, one LSTM step per frame;
* from 96 Hz (where ``rate_hz / 2`` reaches 0.8 x 60 Hz), a **stride** ``n`` (2 at 96-146 Hz, 3
  from 147 Hz, ...): one LSTM step is committed every ``n`` input frames (the frame clock's phase
  is in the state); the frames in between *peek*, i.e. take the output of one step from the last
  committed state on their own input, without keeping that step.

Causal in all cases: frame ``t``'s output depends on frames ``<= t`` only. Where the LSTM clock
falls outside ``RATE_FACTOR_RANGE`` (only a forced ``substeps`` can do that) the call is refused
with :class:`AugmenterRateError` unless ``allow_rate_mismatch=True``, which warns
(:class:`AugmenterRateWarning`) and runs anyway.

**Missing input.** A frame whose part input is not finite is flagged: that part's markers are
NaN, its LSTM state and its previous-frame memory are held, so the next valid frame continues (and
interpolates) from the last valid one. The stride's phase still advances (a missing frame still
takes its time).

**Lengths.** Whole sequences run through :func:`humar_jax.chunks.scan_chunks`: a handful of
padded chunk lengths (16, 32, ... 256 frames; only the last chunk is padded, with NaN, i.e. held
LSTM state, so real frames are unaffected) instead of one compilation per sequence length. The
state after the padding is not returned (the stride's phase counted the padded frames).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.augmenter.spec import RATE_FACTOR_RANGE, TRAINING_RATE_HZ
from humar_jax.chunks import scan_chunks
from humar_jax.conventions import world_from_yup, yup_from_world
from humar_jax.errors import ConfigError, HumarError
from humar_jax.precision import full_f32
from humar_jax.skeletons import HALPE26
from humar_jax.validate import check_rate_hz, check_subject

_RHIP = HALPE26.index("RHip")
_LHIP = HALPE26.index("LHip")
#: Longest chunk (frames) of the sequence kernels; shorter sequences use powers of two >= 16.
CHUNK_FRAMES = 256
MIN_CHUNK_FRAMES = 16


class AugmenterRateError(HumarError):
    """The input rate cannot be brought close enough to the augmenter's training rate."""


class AugmenterRateWarning(UserWarning):
    """The augmenter runs far from its training rate because the caller allowed it."""


# ----------------------------------------------------------------------------------------------
# Rate
# ----------------------------------------------------------------------------------------------


def plan_rate(rate_hz: float | None, substeps: int | None = None, allow_rate_mismatch: bool = False,
              training_rate_hz: float = TRAINING_RATE_HZ) -> tuple[int, int]:
    """How input at ``rate_hz`` (``None``: the training rate) drives the LSTM: ``(substeps, stride)``.

    The LSTM runs ``substeps`` steps per input frame (slow input) or commits one step every
    ``stride`` frames (fast input; the frames in between peek), never both above 1; its clock is
    then ``rate_hz * substeps / stride``. ``substeps=None`` picks, among the candidates whose clock
    factor (clock / training rate) lies in ``RATE_FACTOR_RANGE``, the one with the factor nearest
    1 in ratio (among all when none does); an integer forces ``substeps`` (and ``stride = 1``;
    ``substeps=1`` is no adaptation). Refuses (:class:`AugmenterRateError`) when the factor is
    outside ``RATE_FACTOR_RANGE``, unless ``allow_rate_mismatch`` (then an
    :class:`AugmenterRateWarning`).
    """
    rate = training_rate_hz if rate_hz is None else check_rate_hz("the input rate", rate_hz)
    lo_f, hi_f = RATE_FACTOR_RANGE

    def factor(c):
        return c[0] * rate / (c[1] * training_rate_hz)

    def inside(c):
        return lo_f - 1e-9 <= factor(c) <= hi_f + 1e-9

    if substeps is None:
        k = max(1, math.floor(training_rate_hz / rate))
        n = max(1, math.floor(rate / training_rate_hz))
        cands = [(k, 1), (k + 1, 1)] + [(1, m) for m in (n, n + 1) if m > 1]
        plan = min([c for c in cands if inside(c)] or cands, key=lambda c: abs(math.log(factor(c))))
    else:
        if int(substeps) != substeps or substeps < 1:
            raise ConfigError(f"substeps must be a whole number >= 1 (LSTM steps per input frame), got {substeps}")
        plan = (int(substeps), 1)
    if not inside(plan):
        clock = rate * plan[0] / plan[1]
        msg = (
            f"the marker augmenter was trained at {training_rate_hz:g} Hz; input at {rate:g} Hz with {plan[0]} LSTM "
            f"step(s) per frame runs it at {clock:g} Hz ({factor(plan):.3g} x its training rate, outside "
            f"{lo_f:g}-{hi_f:g} x), which degrades the markers (docs/augmenter.md, 'Input rate')."
        )
        fix = (f" Resample the input to {training_rate_hz:g} Hz first"
               if substeps is None else " Leave substeps automatic (--substeps 0)")
        if not allow_rate_mismatch:
            raise AugmenterRateError(msg + fix + ", or pass allow_rate_mismatch=True (--allow-rate-mismatch) to run anyway.")
        warnings.warn(msg, AugmenterRateWarning, stacklevel=3)
    return plan


def plan_substeps(rate_hz: float | None, substeps: int | None = None, allow_rate_mismatch: bool = False,
                  training_rate_hz: float = TRAINING_RATE_HZ) -> int:
    """LSTM sub-steps per input frame at ``rate_hz``: ``plan_rate(...)[0]`` (1 from 0.8 x the
    training rate up: 48 Hz for a 60 Hz model)."""
    return plan_rate(rate_hz, substeps, allow_rate_mismatch, training_rate_hz)[0]


@partial(jax.tree_util.register_dataclass)
@dataclass(frozen=True)
class StreamState:
    """Streaming state of an :class:`~humar_jax.augmenter.net.Augmenter` over ``batch`` streams.

    Attributes:
        lstm: per part ``(layers, 2, *batch, hidden)``; ``[l, 0]`` layer ``l``'s ``h``, ``[l, 1]`` its ``c``.
        x_prev: per part ``(*batch, 3F + 2)``, the last valid z-scored input (NaN: none yet), the
            start of the next frame's interpolation; ``None`` when ``substeps == 1``.
        phase: ``()`` int32, input frames since the last committed LSTM step modulo ``stride``
            (the same for every stream); ``None`` when ``stride == 1``.
        rate_hz: input frame rate (static: with the model's training rate it decides ``substeps``
            and ``stride``).
        substeps: LSTM steps per input frame (static; > 1 only below 0.8 x the training rate,
            48 Hz for a 60 Hz model).
        stride: input frames per committed LSTM step (static; > 1 only from 1.6 x the training
            rate, 96 Hz for a 60 Hz model).
    """

    lstm: tuple
    x_prev: tuple | None
    phase: jax.Array | None = None
    rate_hz: float = field(default=TRAINING_RATE_HZ, metadata=dict(static=True))
    substeps: int = field(default=1, metadata=dict(static=True))
    stride: int = field(default=1, metadata=dict(static=True))


def _plan(aug, rate_hz, substeps, allow_rate_mismatch) -> tuple[float, int, int]:
    """``(input rate, substeps, stride)`` of ``aug`` at ``rate_hz`` (``None``: its training rate)."""
    train_hz = aug.training_rate_hz
    k, n = plan_rate(rate_hz, substeps, allow_rate_mismatch, train_hz)
    return (train_hz if rate_hz is None else float(rate_hz)), k, n


def init_state(aug, batch_shape: tuple[int, ...] = (), rate_hz: float | None = None, substeps: int | None = None,
               allow_rate_mismatch: bool = False) -> StreamState:
    """Zero state for ``batch_shape`` streams of input at ``rate_hz`` (``None``: the model's
    training rate, ``aug.training_rate_hz``). ``substeps``/``allow_rate_mismatch``: see
    :func:`plan_rate` (run against ``aug.training_rate_hz``)."""
    rate, k, n = _plan(aug, rate_hz, substeps, allow_rate_mismatch)
    return _zero_state(aug, tuple(batch_shape), rate, k, n)


def zero_carry(num_layers: int, hidden: int, batch_shape: tuple[int, ...] = (), dtype=jnp.float32) -> tuple:
    """The zero LSTM state in the network's layout (:class:`~humar_jax.augmenter.net.AugmenterLSTM`):
    per layer ``(h, c)``, each ``(*batch_shape, hidden)``. Streaming and training both start here."""
    zeros = jnp.zeros((*batch_shape, hidden), dtype)
    return tuple((zeros, zeros) for _ in range(num_layers))


def _pack(carry) -> jax.Array:
    """Per-layer ``(h, c)`` -> one array ``(L, 2, ..., H)``."""
    return jnp.stack([jnp.stack(hc) for hc in carry])


def _zero_state(aug, batch_shape: tuple[int, ...], rate_hz: float, substeps: int, stride: int = 1) -> StreamState:
    """:func:`init_state` without the rate check (also traced inside kernels)."""
    lstm = tuple(_pack(zero_carry(p.num_layers, p.hidden, batch_shape)) for p in aug.parts)
    x_prev = None
    if substeps > 1:
        x_prev = tuple(jnp.full((*batch_shape, p.mean.shape[-1]), jnp.nan, jnp.float32) for p in aug.parts)
    phase = jnp.zeros((), jnp.int32) if stride > 1 else None
    return StreamState(lstm=lstm, x_prev=x_prev, phase=phase, rate_hz=rate_hz, substeps=substeps, stride=stride)


# ----------------------------------------------------------------------------------------------
# Kernels
# ----------------------------------------------------------------------------------------------


def raw_features(kp_world_m, height_m, mass_kg, feature_names: tuple[str, ...]):
    """The augmenter's input before z-scoring, the one definition (streaming and training):
    ``kp_world_m (..., 26, 3)`` HALPE26 world Z-up metres -> ``(x (..., 3F + 2), mid_model_m (..., 3))``:
    the model-frame (Y-up) keypoints ``feature_names`` relative to the mid-hip over the height,
    then height and mass; ``mid_model_m`` is the mid-hip in the model frame. NumPy in, NumPy out
    (its dtype kept); a JAX array (or tracer) in, JAX out. ``height_m``/``mass_kg``: scalars or ``(...)``."""
    xp = jnp if isinstance(kp_world_m, jax.Array) else np
    kp = yup_from_world(kp_world_m)
    mid = 0.5 * (kp[..., _RHIP, :] + kp[..., _LHIP, :])
    h = xp.asarray(height_m, kp.dtype)
    idx = np.asarray(HALPE26.indices(feature_names))
    rel = (kp[..., idx, :] - mid[..., None, :]) / h[..., None, None]
    batch = rel.shape[:-2]
    x = xp.concatenate(
        [
            rel.reshape(*batch, 3 * len(idx)),
            xp.broadcast_to(h, batch)[..., None],
            xp.broadcast_to(xp.asarray(mass_kg, kp.dtype), batch)[..., None],
        ],
        axis=-1,
    )
    return x, mid


def _lstm(part, packed, x):
    """One LSTM step of ``part`` on the packed state ``(L, 2, ..., H)``: ``-> (packed, y (..., 3R))``."""
    carry = tuple((packed[i, 0], packed[i, 1]) for i in range(part.num_layers))
    new_carry, y = part.net.apply({"params": part.params}, carry, x)
    return _pack(new_carry), y


def _part_step(part, packed, x_prev, substeps: int, commit, kp_world_m, height_m, mass_kg):
    """One input frame of one part: ``substeps`` LSTM steps (see the module docstring), kept only
    where the input is valid and ``commit`` (``None``: always; else a traced bool, False = peek).

    Returns ``(packed, x_prev, markers_model_m (..., R, 3), valid (...,))``. The LSTM state is one
    array per part rather than 2L small ones: fewer buffers per call (about 20 us per frame on CPU).
    """
    x_raw, mid_m = raw_features(kp_world_m, height_m, mass_kg, part.feature_names)
    x = (x_raw - part.mean) / part.std
    valid = jnp.all(jnp.isfinite(x), axis=-1)
    x_safe = jnp.where(valid[..., None], x, 0.0)
    if substeps == 1:
        new_packed, y = _lstm(part, packed, x_safe)
    else:
        start = jnp.where(jnp.all(jnp.isfinite(x_prev), axis=-1, keepdims=True), x_prev, x_safe)
        frac = jnp.arange(1, substeps + 1, dtype=x_safe.dtype) / substeps  # last one exactly 1

        def sub(p, a):
            return _lstm(part, p, (1.0 - a) * start + a * x_safe)  # a = 1: exactly x_safe

        new_packed, ys = jax.lax.scan(sub, packed, frac)
        y = ys[-1]
        x_prev = jnp.where(valid[..., None], x_safe, x_prev)
    keep = valid if commit is None else valid & commit
    new_packed = jnp.where(keep[..., None], new_packed, packed)
    y = y.reshape(*y.shape[:-1], len(part.response_names), 3)
    markers = y * height_m[..., None, None] + mid_m[..., None, :]
    markers = jnp.where(valid[..., None, None], markers, jnp.nan)
    return new_packed, x_prev, world_from_yup(markers), valid


@full_f32
def _step_kernel(aug, state: StreamState, kp_world_m, height_m, mass_kg):
    """All parts, one frame: ``(state, (..., 26, 3)) -> (state, (..., M, 3), valid (..., P))``."""
    dtype = jnp.float32
    kp_world_m = jnp.asarray(kp_world_m, dtype)
    batch = kp_world_m.shape[:-2]
    height_m = jnp.broadcast_to(jnp.asarray(height_m, dtype), batch)
    mass_kg = jnp.broadcast_to(jnp.asarray(mass_kg, dtype), batch)
    prevs = state.x_prev if state.x_prev is not None else (None,) * len(aug.parts)
    commit = None if state.phase is None else state.phase == 0
    lstm, x_prev, outs, flags = [], [], [], []
    for part, packed, prev in zip(aug.parts, state.lstm, prevs):
        c, xp, m, v = _part_step(part, packed, prev, state.substeps, commit, kp_world_m, height_m, mass_kg)
        lstm.append(c)
        x_prev.append(xp)
        outs.append(m)
        flags.append(v)
    phase = None if state.phase is None else (state.phase + 1) % state.stride
    new = StreamState(tuple(lstm), tuple(x_prev) if state.x_prev is not None else None, phase,
                      state.rate_hz, state.substeps, state.stride)
    return new, jnp.concatenate(outs, axis=-2), jnp.stack(flags, axis=-1)


def step_kernel(aug, state: StreamState, kp_world_m, height_m, mass_kg):
    """One frame, traceable and unchecked, for other jitted kernels (the fused pipeline step):
    ``(state, kp (..., 26, 3)) -> (state, markers_world_m (..., M, 3), valid (..., P))``."""
    return _step_kernel(aug, state, kp_world_m, height_m, mass_kg)


@jax.jit
def _step_jit(aug, state, kp_world_m, height_m, mass_kg):
    return _step_kernel(aug, state, kp_world_m, height_m, mass_kg)


def _scan_kernel(aug, state, kp_tm, height_m, mass_kg):
    """Time-major ``(T, ..., 26, 3)`` -> ``(state, (markers (T, ..., M, 3), valid (T, ..., P)))``."""

    def body(s, kp):
        s, m, f = _step_kernel(aug, s, kp, height_m, mass_kg)
        return s, (m, f)

    return jax.lax.scan(body, state, kp_tm)


_chunk_jit = jax.jit(_scan_kernel)


@partial(jax.jit, static_argnames=("rate_hz", "substeps", "stride"))
def _window_chunk_jit(aug, windows_tm, height_m, mass_kg, rate_hz: float, substeps: int, stride: int):
    """``windows_tm (W, C, 26, 3)``: C windows of W frames, each from a zero state; returns
    ``(markers (C, M, 3), valid (C, P))`` of every window's last frame."""
    state = _zero_state(aug, windows_tm.shape[1:2], rate_hz, substeps, stride)
    _, (m, f) = _scan_kernel(aug, state, windows_tm, height_m, mass_kg)
    return m[-1], f[-1]


def _sequence_jit(aug, kp_seq_world_m, height_m, mass_kg):
    """Benchmark helper, private (``experiments/`` import it from here): whole sequence at the
    model's training rate, time axis ``-3``, one compile per length: ``-> (state, markers (..., T, M, 3), valid (..., T, P))``."""
    kp = jnp.asarray(kp_seq_world_m, jnp.float32)
    state, (m, f) = _chunk_jit(aug, init_state(aug, kp.shape[:-3]), jnp.moveaxis(kp, -3, 0), height_m, mass_kg)
    return state, jnp.moveaxis(m, 0, -3), jnp.moveaxis(f, 0, -2)


# ----------------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------------


def _check_kp(kp, lead: int) -> None:
    shape = np.shape(kp)
    if len(shape) < 2 + lead or shape[-2:] != (HALPE26.size, 3):
        raise ValueError(f"keypoints must be (..., {'T, ' if lead else ''}{HALPE26.size}, 3) HALPE26 order, got {shape}")


def _subject_arrays(height_m, mass_kg):
    check_subject(height_m, mass_kg)
    return jnp.asarray(height_m, jnp.float32), jnp.asarray(mass_kg, jnp.float32)


def step_flagged(aug, state: StreamState, keypoints_world_m, height_m, mass_kg):
    """One streaming frame, with validity flags.

    Args:
        state: from :func:`init_state` (which fixes the input rate) or a previous step.
        keypoints_world_m: ``(..., 26, 3)`` HALPE26 order, world Z-up metres (NaN = missing).
        height_m, mass_kg: scalars or ``(...)`` per stream.
    Returns:
        ``(state, markers_world_m (..., 43, 3), valid (..., P))``: ``valid[..., p]`` is False where
        part ``p`` (0 lower, 1 upper) lacked a finite input this frame; its markers are then NaN
        and its state was held.
    """
    _check_kp(keypoints_world_m, 0)
    if not isinstance(state, StreamState):
        raise TypeError("state must come from augmenter.init_state(aug, batch_shape, rate_hz=...)")
    check_subject(height_m, mass_kg)
    return _step_jit(aug, state, keypoints_world_m, height_m, mass_kg)


def step(aug, state: StreamState, keypoints_world_m, height_m, mass_kg):
    """One streaming frame: ``(state, keypoints (..., 26, 3)) -> (state, markers_world_m (..., 43, 3))``.

    Markers are in ``aug.marker_names`` order (``AUGMENTED_MARKERS`` for the installed model). The
    input rate is the state's (:func:`init_state`). See :func:`step_flagged` for validity flags.
    """
    state, markers, _ = step_flagged(aug, state, keypoints_world_m, height_m, mass_kg)
    return state, markers


def augment_sequence(aug, keypoints_world_m, height_m, mass_kg, return_valid: bool = False, *,
                     rate_hz: float | None = None, substeps: int | None = None, allow_rate_mismatch: bool = False):
    """Whole sequence ``(..., T, 26, 3)`` at ``rate_hz`` -> markers ``(..., T, 43, 3)`` (NumPy),
    from a zero state; equal to streaming :func:`step` frame by frame. ``rate_hz=None`` means the
    model's training rate (``aug.training_rate_hz``); ``substeps``/``allow_rate_mismatch``: see
    :func:`plan_rate`."""
    _check_kp(keypoints_world_m, 1)
    h, m = _subject_arrays(height_m, mass_kg)
    kp = np.asarray(keypoints_world_m, np.float32)
    state = init_state(aug, kp.shape[:-3], rate_hz, substeps, allow_rate_mismatch)
    _, (mk, valid) = scan_chunks(lambda s, x: _chunk_jit(aug, s, x, h, m), state, np.moveaxis(kp, -3, 0),
                                 CHUNK_FRAMES, np.nan, MIN_CHUNK_FRAMES)
    if mk is None:  # T = 0
        mk = np.zeros((0, *kp.shape[:-3], len(aug.marker_names), 3), np.float32)
        valid = np.zeros((0, *kp.shape[:-3], len(aug.parts)), bool)
    markers, valid = np.moveaxis(mk, 0, -3), np.moveaxis(valid, 0, -2)
    return (markers, valid) if return_valid else markers


def augment_windowed(aug, keypoints_world_m, height_m, mass_kg, window: int = 30, *, rate_hz: float | None = None,
                     substeps: int | None = None, allow_rate_mismatch: bool = False):
    """OpenCap / rt-cosmik mode: frame ``t``'s markers from a fresh run over frames ``t-window+1 .. t``.

    ``keypoints_world_m (T, 26, 3)`` at ``rate_hz`` -> ``(T, 43, 3)`` (NumPy); the first
    ``window - 1`` frames use the frames available. Costs ``window x substeps`` LSTM steps per
    frame instead of ``substeps``.
    """
    _check_kp(keypoints_world_m, 1)
    if np.ndim(keypoints_world_m) != 3:
        raise ValueError("augment_windowed takes one sequence (T, 26, 3)")
    if window < 1:
        raise ValueError(f"window must be >= 1 frame, got {window}")
    h, m = _subject_arrays(height_m, mass_kg)
    kp = np.asarray(keypoints_world_m, np.float32)
    rate, k, n = _plan(aug, rate_hz, substeps, allow_rate_mismatch)
    padded = np.concatenate([np.full((window - 1, *kp.shape[1:]), np.nan, np.float32), kp])
    # (T, 26, 3, W) view, then (T, W, 26, 3): window t ends at frame t; chunks copy only themselves
    windows = np.moveaxis(np.lib.stride_tricks.sliding_window_view(padded, window, axis=0), -1, 1)

    def kernel(_, w):  # w (C, W, 26, 3)
        return None, _window_chunk_jit(aug, np.moveaxis(w, 1, 0), h, m, rate_hz=rate, substeps=k, stride=n)

    _, out = scan_chunks(kernel, None, windows, CHUNK_FRAMES, np.nan, MIN_CHUNK_FRAMES)
    if out is None:
        return np.zeros((0, len(aug.marker_names), 3), np.float32)
    return out[0]
