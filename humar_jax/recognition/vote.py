"""The paper's vote buffer: a label is confirmed when it fills more than a threshold of the last
``N`` recogniser frames (the paper: 50 % of 2 s), pure and jittable.

The buffer holds the last ``N`` frame labels (``-1`` = none yet); the confirmed label is the most
frequent one when its count exceeds ``threshold x N`` (the full buffer length, so nothing is
confirmed before ``threshold x N`` frames agree), else the previous confirmed label is held. Ties
go to the lowest class index (``argmax``). The robot decoders (:mod:`humar_jax.robot`) and the
fused pipeline step (:mod:`humar_jax.pipeline.fused`) share this one implementation.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class VoteState:
    """``labels (..., N)`` int32, the last ``N`` frame labels (oldest first, ``-1`` = empty);
    ``confirmed (...)`` int32, the current confirmed label (``-1`` = none yet)."""

    labels: jax.Array
    confirmed: jax.Array


def vote_init(frames: int, batch_shape: tuple[int, ...] = ()) -> VoteState:
    """An empty buffer of ``frames`` (>= 1) frame labels."""
    if int(frames) < 1:
        raise ValueError(f"the vote buffer needs >= 1 frame, got {frames}")
    return VoteState(jnp.full((*batch_shape, int(frames)), -1, jnp.int32), jnp.full(batch_shape, -1, jnp.int32))


def vote_step(state: VoteState, label, num_classes: int, threshold) -> VoteState:
    """Push one frame label (``(...)`` int, ``-1`` = none) and update the confirmed label.

    ``num_classes`` is static; ``threshold`` in ``[0, 1)`` may be traced.
    """
    label = jnp.asarray(label, jnp.int32)
    labels = jnp.concatenate([state.labels[..., 1:], label[..., None]], axis=-1)
    counts = jnp.sum(labels[..., None] == jnp.arange(num_classes), axis=-2)  # (..., C)
    best = jnp.argmax(counts, axis=-1).astype(jnp.int32)
    n = labels.shape[-1]
    won = jnp.take_along_axis(counts, best[..., None], axis=-1)[..., 0] > threshold * n
    return VoteState(labels, jnp.where(won, best, state.confirmed))


def vote_sequence(frame_labels, frames: int, num_classes: int, threshold: float) -> np.ndarray:
    """Confirmed labels of a whole ``(T,)`` label sequence (NumPy in, NumPy out), by a scan of
    :func:`vote_step` from an empty buffer."""

    def body(s, y):
        s = vote_step(s, y, num_classes, threshold)
        return s, s.confirmed

    _, out = jax.lax.scan(body, vote_init(frames), jnp.asarray(frame_labels, jnp.int32))
    return np.asarray(out)
