"""Sequences of any length through a few fixed-shape jitted calls: the one chunked scan.

A jitted kernel compiles once per input shape, so feeding it whole sequences compiles once per
length. :func:`scan_chunks` instead cuts the time axis into chunks of a few fixed lengths, pads the
last one with a fill value, calls ``carry, ys = kernel(carry, xs_chunk)`` on each chunk in order
(carrying the kernel's state between calls) and returns the outputs of the real frames only. Used
by the augmenter (sequences, windows, training validation), ``humar ik`` and ``humar triangulate``.

Padding is trailing and only the last chunk is padded, so every real frame runs from the exact
carry and, for a causal kernel (output at frame ``t`` depends on frames ``<= t`` only), its output
never depends on padded frames. The carry *returned* after the last chunk has also seen the padded
frames: it equals the unpadded carry only for kernels whose whole state ignores fill input. The
augmenter's does not quite: it holds its LSTM state and previous input on NaN keypoints, but its
stride phase (input from 96 Hz at a 60 Hz training rate) counts every frame, padded ones included.
Every caller here (augmenter sequences and windows, training validation, ``run_ik``, ``humar
triangulate``) discards that final carry, so their results are exact.

Chunk lengths: with ``min_frames`` set, a sequence of ``n <= chunk_frames`` frames runs as one
chunk of the next power of two ``>= max(n, min_frames)`` (at most twice the work, and only
``log2(chunk_frames / min_frames) + 1`` shapes ever); longer ones as chunks of ``chunk_frames``,
the remainder padded the same way. With ``min_frames=None`` every chunk is ``chunk_frames`` long
(one shape, for kernels whose compilation is expensive, e.g. the IK).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import numpy as np

from humar_jax import interrupts


def chunk_lengths(n_frames: int, chunk_frames: int, min_frames: int | None = None) -> list[tuple[int, int]]:
    """``[(real frames, padded length), ...]`` of the chunks :func:`scan_chunks` cuts ``n_frames`` into."""
    if chunk_frames < 1 or (min_frames is not None and not 1 <= min_frames <= chunk_frames):
        raise ValueError(f"need 1 <= min_frames <= chunk_frames, got {min_frames}, {chunk_frames}")
    out = []
    for start in range(0, n_frames, chunk_frames):
        n = min(chunk_frames, n_frames - start)
        if min_frames is None:
            out.append((n, chunk_frames))
        else:
            out.append((n, min(chunk_frames, max(min_frames, 1 << (n - 1).bit_length()))))
    return out


def _pad(a: np.ndarray, length: int, fill) -> np.ndarray:
    if a.shape[0] == length:
        return a
    pad = np.full((length - a.shape[0], *a.shape[1:]), fill, dtype=a.dtype)
    return np.concatenate([a, pad], axis=0)


def scan_chunks(
    kernel: Callable,
    carry,
    xs,
    chunk_frames: int,
    fill=np.nan,
    min_frames: int | None = None,
    on_chunk: Callable[[int], None] | None = None,
):
    """Run ``carry, ys = kernel(carry, xs_chunk)`` over the time axis (axis 0) of ``xs`` in chunks.

    Args:
        kernel: a jitted function; ``xs_chunk`` has the structure of ``xs`` with a leading axis
            of one of the padded lengths, and its ``ys`` must have that leading axis too.
        carry: the kernel's state before the first frame (any pytree, passed through unchanged
            in structure).
        xs: a pytree of arrays sharing their leading (time) length ``T``; NumPy is cheapest.
        fill: the padding value, a scalar for every leaf or a pytree matching ``xs``.
        min_frames, chunk_frames: see the module docstring.
        on_chunk: called with the number of real frames after each chunk (progress bars).
    Returns:
        ``(carry, ys)``: ``ys`` as NumPy arrays with leading length ``T`` (the padded frames'
        outputs dropped). ``T = 0`` calls nothing and returns ``(carry, None)``.
    """
    leaves, treedef = jax.tree.flatten(xs)
    leaves = [np.asarray(a) for a in leaves]
    n_frames = leaves[0].shape[0]
    if any(a.shape[0] != n_frames for a in leaves):
        raise ValueError(f"xs leaves disagree on their time length: {[a.shape[0] for a in leaves]}")
    fills = jax.tree.leaves(fill) if not np.isscalar(fill) else [fill] * len(leaves)
    if len(fills) != len(leaves):
        raise ValueError("fill must be a scalar or match the structure of xs")
    outs = []
    start = 0
    for n, length in chunk_lengths(n_frames, chunk_frames, min_frames):
        interrupts.checkpoint()  # a Ctrl-C lost in a gc callback stops here, between chunks
        chunk = [_pad(a[start : start + n], length, f) for a, f in zip(leaves, fills)]
        carry, ys = kernel(carry, jax.tree.unflatten(treedef, chunk))
        outs.append(jax.tree.map(lambda y, n=n: np.asarray(y)[:n], ys))
        start += n
        if on_chunk is not None:
            on_chunk(n)
    if not outs:
        return carry, None
    if len(outs) == 1:
        return carry, outs[0]
    return carry, jax.tree.map(lambda *ys: np.concatenate(ys, axis=0), *outs)
