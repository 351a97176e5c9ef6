"""Camera rigs for HUMAR-S: the paper's stereo pair and variants (wide baseline, converging axes,
a pair carried by a mobile robot). A rig is either static (:class:`~humar_jax.camera.model.CameraRig`)
or, for the moving variant, per-frame extrinsics ``R_cam_world (T, V, 3, 3)``, ``t (T, V, 3)``.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from humar_jax.camera import model as cameras
from humar_jax.errors import ConfigError

RIG_KINDS = ("default", "wide", "converging", "moving")
#: Where the subject acts (middle of the walkable area, chest height), world metres.
SUBJECT_CENTRE_WORLD_M = (0.0, -0.25, 1.0)


def static_rig(kind: str) -> cameras.CameraRig:
    """``default``: the paper's pair (30 cm, parallel); ``wide``: 2.0 m baseline aimed at the subject
    area; ``converging``: 0.8 m baseline, optical axes crossing at the subject (toe-in ~7 deg)."""
    if kind in ("default", "moving"):
        return cameras.default_stereo_rig()
    base = cameras.default_stereo_rig()
    K = np.asarray(base.K[0], dtype=np.float64)
    size = tuple(base.size_wh[0])
    if kind == "wide":
        xs, y, z = (-1.0, 1.0), 3.0, 1.4
    elif kind == "converging":
        xs, y, z = (-0.4, 0.4), 3.0, 1.2
    else:
        raise ConfigError(f"unknown rig {kind!r}; choose one of {', '.join(RIG_KINDS)}")
    cams = [
        cameras.look_at_camera((x, y, z), SUBJECT_CENTRE_WORLD_M, K, None, size, name=f"cam_{i + 1:02d}")
        for i, x in enumerate(xs)
    ]
    return cameras.stack_cameras(cams)


def moving_extrinsics(time_s: np.ndarray, rng: np.random.Generator, base: cameras.CameraRig):
    """Per-frame extrinsics of the default pair mounted on a mobile robot.

    The robot drives slowly along a lateral arc (x +-1.2 m, 0.05 Hz-ish, distance 2.6-3.6 m to the
    subject area) and yaws so that its optical axes keep pointing at the subject area; camera height
    bobs by +-1 cm (floor). Returns ``(R_cam_world (T, V, 3, 3), t_cam_world_m (T, V, 3))``.
    """
    T = time_s.size
    f1, f2 = rng.uniform(0.03, 0.06), rng.uniform(0.02, 0.04)
    ph1, ph2 = rng.uniform(0, 2 * np.pi, 2)
    x = 1.2 * np.sin(2 * np.pi * f1 * time_s + ph1)
    y = 3.1 + 0.4 * np.sin(2 * np.pi * f2 * time_s + ph2)
    z = 1.2 + 0.01 * np.sin(2 * np.pi * 1.3 * time_s)
    tx, ty, tz = SUBJECT_CENTRE_WORLD_M
    yaw = np.arctan2(-(tx - x), ty - y)  # heading (about +Z) of the optical axis, 0 = world +Y
    # default pair: optical axis -Y, image right -X, image down -Z; rotate it about Z by (yaw - pi)
    R0 = np.asarray(base.R_cam_world, dtype=np.float64)  # (V, 3, 3) world -> cam
    c0 = np.asarray(base.camera_centres_world_m(), dtype=np.float64)  # (V, 3)
    rig_c = c0.mean(axis=0)
    a = yaw - np.pi
    Rz = np.zeros((T, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = np.cos(a), -np.sin(a), np.sin(a), np.cos(a), 1.0
    centres = np.einsum("tij,vj->tvi", Rz, c0 - rig_c) + np.stack([x, y, z], -1)[:, None]
    R = np.einsum("vij,tkj->tvik", R0, Rz)  # R_cam_world(t) = R0 Rz(t)^T
    t = -np.einsum("tvij,tvj->tvi", R, centres)
    return R, t


def per_frame_rig(rig: cameras.CameraRig, R_cam_world, t_cam_world_m) -> cameras.CameraRig:
    """``rig`` with per-frame extrinsics ``R_cam_world (T, V, 3, 3)``, ``t_cam_world_m (T, V, 3)``
    (from :func:`moving_extrinsics`): every leaf gains a leading ``T`` axis, to ``vmap`` over frames."""
    lead = tuple(R_cam_world.shape[:1])
    return dataclasses.replace(
        rig,
        K=jnp.broadcast_to(rig.K, lead + rig.K.shape),
        dist=jnp.broadcast_to(rig.dist, lead + rig.dist.shape),
        R_cam_world=jnp.asarray(R_cam_world, jnp.float32),
        t_cam_world_m=jnp.asarray(t_cam_world_m, jnp.float32),
    )
