"""Differentiable forward kinematics of the 22-DoF body model (JAX).

``forward_kinematics(model, root (6,), q_rad (22,)) -> FKResult``: segment poses in the Z-up world,
joint centres, the 43 OpenCap ``_study`` markers and the 26 HALPE26 keypoints, in one call. Pure,
``jit``/``vmap``/``grad``-able; the topology is static (module constants), every number traced.
float32 by default; float64 when the inputs are float64 (``jax_enable_x64``).

Root: OpenSim pelvis coordinates ``(tx, ty, tz, tilt, list, rotation)`` (``docs/conventions.md``):
``R_ground_pelvis = Rz(tilt) Rx(list) Ry(rotation)`` and the translation in the Y-up ground frame;
``R_world_pelvis = C R_ground_pelvis``, ``p_world = C t`` with ``C`` the Y-up -> Z-up permutation.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.body import topology as topo
from humar_jax.body.rotations import rot_zxy
from humar_jax.conventions import C_WORLD_YUP
from humar_jax.body.model import BodyModel
from humar_jax.precision import full_f32


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FKResult:
    """Forward-kinematics output (leading batch axes allowed under ``vmap``).

    Attributes:
        R_world_segment: ``(S, 3, 3)`` segment orientations (columns: segment X, Y, Z in world).
        p_world_segment_m: ``(S, 3)`` segment origins (proximal joint centres; pelvis mid-ASIS).
        joint_centres_world_m: ``(J, 3)`` joint centres, ``topology.JOINT_NAMES`` order.
        markers_world_m: ``(43, 3)`` ``MARKER_NAMES`` order.
        keypoints_world_m: ``(26, 3)`` HALPE26 order.
    """

    R_world_segment: jax.Array
    p_world_segment_m: jax.Array
    joint_centres_world_m: jax.Array
    markers_world_m: jax.Array
    keypoints_world_m: jax.Array


def pelvis_rotation_ground(root: jax.Array) -> jax.Array:
    """``(3, 3)`` ``R_ground_pelvis = Rz(tilt) Rx(list) Ry(rotation)`` (OpenSim pelvis coordinates)."""
    return rot_zxy(root[3], root[4], root[5])


_SLOT_DOF = np.maximum(topo.SLOT_DOF, 0)
_SLOT_IS_DOF = topo.SLOT_DOF >= 0


def joint_angles(model: BodyModel, q_rad: jax.Array) -> jax.Array:
    """``(S, 3)`` the (Z, X, Y) angles of every segment's joint (row 0 unused): signed coordinates
    or the model's constants."""
    sign = jnp.asarray(topo.SLOT_SIGN, dtype=q_rad.dtype)
    vals = jnp.where(_SLOT_IS_DOF, q_rad[_SLOT_DOF], model.joint_const_rad.astype(q_rad.dtype))
    return sign * vals


@full_f32
def forward_kinematics(model: BodyModel, root: jax.Array, q_rad: jax.Array) -> FKResult:
    """Segment poses, joint centres, markers and keypoints for one pose.

    Args:
        model: the subject (:func:`~humar_jax.body.model.default_model` or a calibrated one).
        root: ``(6,)`` OpenSim pelvis coordinates (tx, ty, tz [m, Y-up ground], tilt, list,
            rotation [rad]).
        q_rad: ``(22,)`` joint coordinates, ``DOF_NAMES`` order.

    Returns:
        :class:`FKResult` in the Z-up world frame, metres.
    """
    root = jnp.asarray(root)
    q_rad = jnp.asarray(q_rad)
    assert root.shape == (6,), f"root must be (6,), got {root.shape}"
    assert q_rad.shape == (22,), f"q_rad must be (22,), got {q_rad.shape}"
    dtype = jnp.result_type(root.dtype, q_rad.dtype, model.joint_offset_m.dtype, jnp.float32)
    root = root.astype(dtype)
    q_rad = q_rad.astype(dtype)
    C = jnp.asarray(C_WORLD_YUP, dtype=dtype)
    ang = joint_angles(model, q_rad)
    R_joint = rot_zxy(ang[:, 0], ang[:, 1], ang[:, 2])  # (S, 3, 3)
    offset = model.joint_offset_m.astype(dtype)
    Rs = [C @ pelvis_rotation_ground(root)]
    ps = [C @ root[:3]]
    for s in range(1, topo.NUM_SEGMENTS):
        par = topo.SEGMENT_PARENTS[s]
        Rs.append(Rs[par] @ R_joint[s])
        ps.append(ps[par] + Rs[par] @ offset[s])
    R = jnp.stack(Rs)
    p = jnp.stack(ps)

    def place(seg_idx: np.ndarray, local: jax.Array) -> jax.Array:
        return p[seg_idx] + jnp.einsum("nij,nj->ni", R[seg_idx], local.astype(dtype))

    return FKResult(
        R_world_segment=R,
        p_world_segment_m=p,
        joint_centres_world_m=place(topo.JOINT_SEGMENT, model.joint_local_m),
        markers_world_m=place(topo.MARKER_SEGMENT, model.marker_local_m),
        keypoints_world_m=place(topo.KEYPOINT_SEGMENT, model.keypoint_local_m),
    )


#: Jitted FK, created once (shapes are fixed, so one compile per dtype).
forward_kinematics_jit = jax.jit(forward_kinematics)
#: Jitted FK over a leading frame axis: ``root (T, 6)``, ``q_rad (T, 22)``.
forward_kinematics_batch = jax.jit(jax.vmap(forward_kinematics, in_axes=(None, 0, 0)))


def neutral_root(pelvis_height_m: float | jax.Array = 0.0) -> jax.Array:
    """``(6,)`` root with the pelvis origin ``pelvis_height_m`` above the ground origin, facing +Y world."""
    return jnp.zeros(6).at[1].set(pelvis_height_m)


def standing_root(model: BodyModel) -> jax.Array:
    """``(6,)`` root that puts the neutral (all-zero) pose's lowest foot point on the floor (z = 0)."""
    res = forward_kinematics(model, jnp.zeros(6, model.joint_offset_m.dtype), jnp.zeros(22, model.joint_offset_m.dtype))
    z_min = jnp.min(jnp.concatenate([res.markers_world_m[:, 2], res.keypoints_world_m[:, 2]]))
    return jnp.zeros(6, model.joint_offset_m.dtype).at[1].set(-z_min)
