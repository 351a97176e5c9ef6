"""Rotations in the project's Euler order (:data:`humar_jax.conventions.EULER_ORDER`, intrinsic
Z-X-Y: ``R = Rz(a) @ Rx(b) @ Ry(c)``), in JAX, NaN-safe, broadcasting over leading axes."""

from __future__ import annotations

import jax
import jax.numpy as jnp

_EPS = 1e-12


def rot_axis(axis: int, angle: jax.Array) -> jax.Array:
    """``(..., 3, 3)`` rotation by ``angle (...)`` about coordinate axis 0 (X), 1 (Y) or 2 (Z)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    if axis == 0:
        rows = ((o, z, z), (z, c, -s), (z, s, c))
    elif axis == 1:
        rows = ((c, z, s), (z, o, z), (-s, z, c))
    else:
        rows = ((c, -s, z), (s, c, z), (z, z, o))
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def rot_zxy(a: jax.Array, b: jax.Array, c: jax.Array) -> jax.Array:
    """``Rz(a) @ Rx(b) @ Ry(c)`` (intrinsic Z-X-Y), broadcasting over leading axes."""
    return rot_axis(2, a) @ rot_axis(0, b) @ rot_axis(1, c)


def atan2_safe(y: jax.Array, x: jax.Array) -> jax.Array:
    """``arctan2`` with a finite gradient at ``(0, 0)`` (double ``where``)."""
    ok = x * x + y * y > _EPS
    return jnp.where(ok, jnp.arctan2(jnp.where(ok, y, 0.0), jnp.where(ok, x, 1.0)), 0.0)


def decompose_zxy(R: jax.Array) -> jax.Array:
    """``(..., 3)`` angles ``(a, b, c)`` with ``R = Rz(a) Rx(b) Ry(c)``; ``b`` in [-pi/2, pi/2].

    At the singularity (``|b| = pi/2``, where only ``a +- c`` is defined) it returns ``c = 0``.
    Gradients stay finite everywhere.
    """
    cb2 = R[..., 2, 0] ** 2 + R[..., 2, 2] ** 2
    regular = cb2 > _EPS
    b = jnp.where(regular, jnp.arctan2(R[..., 2, 1], jnp.sqrt(jnp.where(regular, cb2, 1.0))),
                  jnp.where(R[..., 2, 1] >= 0, 0.5, -0.5) * jnp.pi)  # fmt: skip
    a = jnp.where(regular, atan2_safe(-R[..., 0, 1], R[..., 1, 1]), atan2_safe(R[..., 1, 0], R[..., 0, 0]))
    c = jnp.where(regular, atan2_safe(-R[..., 2, 0], R[..., 2, 2]), 0.0)
    return jnp.stack([a, b, c], axis=-1)


def nearest_rotation(M: jax.Array) -> jax.Array:
    """The rotation nearest ``M (3, 3)`` in the Frobenius norm (``U diag(1, 1, det) V^T`` of its
    SVD): applied to a sum of rotations, their chordal mean."""
    U, _, Vt = jnp.linalg.svd(M)
    d = jnp.sign(jnp.linalg.det(U @ Vt))
    return U @ jnp.diag(jnp.array([1.0, 1.0, 1.0], M.dtype).at[2].set(d)) @ Vt
