"""Camera model: OpenCV pinhole with (k1, k2, p1, p2, k3) distortion, world->camera extrinsics.

A :class:`CameraRig` holds ``V`` cameras with their parameters stacked along a leading view axis,
as one JAX pytree (names and image sizes are static metadata), so that projection and
triangulation jit and vmap over views, frames and rigs.

Conventions: ``p_cam = R_cam_world @ p_world + t_cam_world_m``; pixel ``(u, v)`` with ``u`` to the
right and ``v`` down, origin at the centre of the top-left pixel (OpenCV). World frame Z up, metres.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class CameraRig:
    """``V`` calibrated cameras, parameters stacked over the leading axis.

    Attributes:
        K: ``(V, 3, 3)`` intrinsic matrices, pixels.
        dist: ``(V, 5)`` OpenCV distortion ``(k1, k2, p1, p2, k3)``.
        R_cam_world: ``(V, 3, 3)`` rotations world -> camera.
        t_cam_world_m: ``(V, 3)`` translations world -> camera, metres.
        names: camera names (static).
        size_wh: image ``(width, height)`` in pixels per camera (static).
    """

    K: jax.Array
    dist: jax.Array
    R_cam_world: jax.Array
    t_cam_world_m: jax.Array
    names: tuple[str, ...] = dataclasses.field(metadata=dict(static=True), default=())
    size_wh: tuple[tuple[int, int], ...] = dataclasses.field(metadata=dict(static=True), default=())

    @property
    def num_views(self) -> int:
        return int(self.K.shape[0])

    def projection_matrices(self) -> jax.Array:
        """``(V, 3, 4)`` pinhole projection matrices ``K [R | t]`` (no distortion)."""
        Rt = jnp.concatenate([self.R_cam_world, self.t_cam_world_m[..., None]], axis=-1)
        return self.K @ Rt

    def camera_centres_world_m(self) -> jax.Array:
        """``(V, 3)`` optical centres in the world frame: ``-R^T t``."""
        return -jnp.einsum("vji,vj->vi", self.R_cam_world, self.t_cam_world_m)

    def select(self, views) -> "CameraRig":
        """Sub-rig of the given view indices (NumPy-style index)."""
        idx = np.asarray(views)
        return dataclasses.replace(
            self,
            K=self.K[idx],
            dist=self.dist[idx],
            R_cam_world=self.R_cam_world[idx],
            t_cam_world_m=self.t_cam_world_m[idx],
            names=tuple(np.asarray(self.names, dtype=object)[idx]) if self.names else (),
            size_wh=tuple(tuple(s) for s in np.asarray(self.size_wh)[idx]) if self.size_wh else (),
        )


def distort_normalised(xy: jax.Array, dist: jax.Array) -> jax.Array:
    """Apply OpenCV radial-tangential distortion to normalised image coordinates ``(..., 2)``.

    ``dist`` is ``(5,)`` ``(k1, k2, p1, p2, k3)`` and broadcasts against ``xy``'s leading axes.
    """
    k1, k2, p1, p2, k3 = (dist[..., i, None] for i in range(5))
    x, y = xy[..., 0:1], xy[..., 1:2]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return jnp.concatenate([xd, yd], axis=-1)


def project(rig: CameraRig, p_world_m: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Project world points into every camera, with distortion.

    Args:
        rig: ``V`` cameras.
        p_world_m: ``(..., 3)`` world points.
    Returns:
        ``(uv_px, depth_m)``: ``(..., V, 2)`` pixels and ``(..., V)`` camera-frame depth (``z``);
        points behind a camera have ``depth_m <= 0`` and meaningless pixels.
    """
    p = jnp.asarray(p_world_m)
    p_cam = jnp.einsum("vij,...j->...vi", rig.R_cam_world, p) + rig.t_cam_world_m
    z = p_cam[..., 2]
    safe_z = jnp.where(jnp.abs(z) > 1e-12, z, 1e-12)
    xy = p_cam[..., :2] / safe_z[..., None]
    xy_d = distort_normalised(xy, rig.dist)
    fx, fy = rig.K[:, 0, 0], rig.K[:, 1, 1]
    cx, cy, skew = rig.K[:, 0, 2], rig.K[:, 1, 2], rig.K[:, 0, 1]
    u = fx * xy_d[..., 0] + skew * xy_d[..., 1] + cx
    v = fy * xy_d[..., 1] + cy
    return jnp.stack([u, v], axis=-1), z
