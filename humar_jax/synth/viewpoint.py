"""Viewpoint transforms of 3D joint centres (JAX, jit/vmap-able).

The paper evaluates viewpoint robustness by applying four random rigid transforms to the test
set's 3D JCPs. :func:`random_rigid` draws such transforms (yaw about the vertical through the
subject, small pitch/roll, a horizontal shift); :func:`paper_test_transforms` gives the four used
for evaluation (fixed by a seed); :func:`moving_camera` gives a smooth per-frame transform, the
points as seen from a camera carried by a moving robot. All transforms act as
``p' = R (p - c) + c + t`` with ``c`` one fixed pivot for the whole sequence (by default the
centroid of all its points over all frames), so a sequence moves as one rigid body: a walk turns
with the body instead of keeping its world direction.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from humar_jax.precision import full_f32


def rot_zyx(yaw, pitch, roll):
    """``(..., 3, 3)`` ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (world Z up)."""
    cz, sz, cy, sy, cx, sx = jnp.cos(yaw), jnp.sin(yaw), jnp.cos(pitch), jnp.sin(pitch), jnp.cos(roll), jnp.sin(roll)
    o, z = jnp.ones_like(cz), jnp.zeros_like(cz)
    Rz = jnp.stack([jnp.stack([cz, -sz, z], -1), jnp.stack([sz, cz, z], -1), jnp.stack([z, z, o], -1)], -2)
    Ry = jnp.stack([jnp.stack([cy, z, sy], -1), jnp.stack([z, o, z], -1), jnp.stack([-sy, z, cy], -1)], -2)
    Rx = jnp.stack([jnp.stack([o, z, z], -1), jnp.stack([z, cx, -sx], -1), jnp.stack([z, sx, cx], -1)], -2)
    return Rz @ Ry @ Rx


def random_rigid(key, shape=(), max_yaw_rad=jnp.pi, max_tilt_rad=0.2, max_shift_m=1.0):
    """Random rigid transforms ``(R (*shape, 3, 3), t (*shape, 3))``: yaw uniform in +-max_yaw,
    pitch/roll uniform in +-max_tilt, horizontal shift uniform in a +-max_shift square."""
    k1, k2, k3, k4 = jax.random.split(key, 4)
    yaw = jax.random.uniform(k1, shape, minval=-max_yaw_rad, maxval=max_yaw_rad)
    pitch = jax.random.uniform(k2, shape, minval=-max_tilt_rad, maxval=max_tilt_rad)
    roll = jax.random.uniform(k3, shape, minval=-max_tilt_rad, maxval=max_tilt_rad)
    xy = jax.random.uniform(k4, shape + (2,), minval=-max_shift_m, maxval=max_shift_m)
    t = jnp.concatenate([xy, jnp.zeros(shape + (1,))], -1)
    return rot_zyx(yaw, pitch, roll), t


def paper_test_transforms(seed: int = 2024):
    """The four random viewpoint transforms of the test set (``R (4, 3, 3)``, ``t (4, 3)``)."""
    return random_rigid(jax.random.PRNGKey(seed), (4,))


@full_f32
def apply_rigid(R, t, p_world_m, pivot_m=None):
    """``p' = R (p - c) + c + t`` on ``p_world_m (..., K, 3)``; ``R (..., 3, 3)``, ``t (..., 3)``
    broadcast over leading axes (per frame or one for all); pivot ``c (3,)`` (or broadcastable to
    ``(..., 3)``) defaults to the centroid of all the finite points of ``p_world_m`` (every
    frame): a fixed point, so the transform of a sequence is rigid across frames too. A missing
    (NaN) point stays NaN and does not spread to the others."""
    p = jnp.asarray(p_world_m)
    assert p.ndim >= 2 and p.shape[-1] == 3, p.shape
    c = jnp.nanmean(p.reshape(-1, 3), axis=0) if pivot_m is None else jnp.asarray(pivot_m)  # NaN = missing point
    c = jnp.broadcast_to(c, p.shape[:-2] + (3,))
    return jnp.einsum("...ij,...kj->...ki", R, p - c[..., None, :]) + (c + t)[..., None, :]


def moving_camera(time_s, key, yaw_amp_rad=0.6, shift_amp_m=0.8, period_s=(20.0, 60.0)):
    """Smooth per-frame transforms ``(R (T, 3, 3), t (T, 3))``: yaw and horizontal shift follow
    slow random sinusoids (period in ``period_s``), as the view of a camera on a moving robot."""
    k1, k2, k3 = jax.random.split(key, 3)
    per = jax.random.uniform(k1, (3,), minval=period_s[0], maxval=period_s[1])
    ph = jax.random.uniform(k2, (3,), minval=0.0, maxval=2 * jnp.pi)
    amp = jax.random.uniform(k3, (3,), minval=0.5, maxval=1.0)
    w = 2 * jnp.pi * jnp.asarray(time_s)[:, None] / per + ph
    yaw = yaw_amp_rad * amp[0] * jnp.sin(w[:, 0])
    t = jnp.stack([shift_amp_m * amp[1] * jnp.sin(w[:, 1]), shift_amp_m * amp[2] * jnp.sin(w[:, 2]), jnp.zeros_like(yaw)], -1)
    zero = jnp.zeros_like(yaw)
    return rot_zyx(yaw, zero, zero), t


apply_rigid_jit = jax.jit(apply_rigid)
