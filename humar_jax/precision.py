"""Full float32 matrix products on every backend.

On GPUs JAX's default precision for float32 matrix products is reduced (TF32 / bf16 passes on
NVIDIA tensor cores): about three significant digits. That is fine for training a Transformer and
wrong for geometry: on an H100 it moved projected pixels by 0.05 px, augmented markers by 2 mm
and flipped Pose2Sim's view-exclusion decisions (measured; see docs/conventions.md). Every kernel
of this package that does geometry or must match a reference is wrapped in :func:`full_f32`,
which traces it under ``jax.default_matmul_precision("highest")``. On CPU it changes nothing.
"""

from __future__ import annotations

import functools

import jax


def full_f32(fn):
    """Decorator: trace ``fn`` with full-precision float32 matrix products (apply below ``jax.jit``)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with jax.default_matmul_precision("highest"):
            return fn(*args, **kwargs)

    return wrapper
