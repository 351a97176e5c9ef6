"""The body model pytree: a subject's numbers on the static 22-DoF topology.

:class:`BodyModel` holds only arrays (traced under ``jax.jit``), so fitting another subject or
changing a limit never recompiles; the topology (segments, parents, rotation sequences, which
segment each marker is fixed to) is in :mod:`humar_jax.body.topology`.

Segment frames are ISB anatomical frames (``X`` anterior, ``Y`` proximal/superior, ``Z`` right,
on both sides), built from markers by :mod:`humar_jax.body.segment_frames`; a segment's origin is its
proximal joint centre (pelvis: mid-ASIS; torso: L5/S1).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.body import topology as topo
from humar_jax.body.anthropometry import template
from humar_jax.body.limits import default_limits_rad
from humar_jax.validate import check_subject

MARKER_NAMES = topo.MARKER_NAMES
KEYPOINT_NAMES = topo.KEYPOINT_NAMES
SEGMENT_NAMES = topo.SEGMENT_NAMES
JOINT_NAMES = topo.JOINT_NAMES


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class BodyModel:
    """A subject's body model (all fields arrays).

    Attributes:
        joint_offset_m: ``(S, 3)`` each segment's origin (proximal joint centre) in its parent's
            frame; row 0 (pelvis, the root) is unused and zero.
        joint_const_rad: ``(S, 3)`` values of the (Z, X, Y) rotation slots that are not
            coordinates (e.g. the static knee varus and tibial torsion), in the side-independent
            sense (see :mod:`~humar_jax.body.topology`); zero in the anthropometric template.
        marker_local_m: ``(43, 3)`` marker positions in their segment frames, ``MARKER_NAMES`` order.
        keypoint_local_m: ``(26, 3)`` HALPE26 keypoints in their segment frames.
        joint_local_m: ``(J, 3)`` joint centres in their segment frames (``JOINT_NAMES``).
        q_limits_rad: ``(22, 2)`` (lower, upper) per coordinate, ``DOF_NAMES`` order.
        segment_mass_kg: ``(S,)``; segment_com_local_m: ``(S, 3)`` (de Leva 1996).
        height_m, mass_kg: ``()`` the subject's stature and body mass.
    """

    joint_offset_m: jax.Array
    joint_const_rad: jax.Array
    marker_local_m: jax.Array
    keypoint_local_m: jax.Array
    joint_local_m: jax.Array
    q_limits_rad: jax.Array
    segment_mass_kg: jax.Array
    segment_com_local_m: jax.Array
    height_m: jax.Array
    mass_kg: jax.Array

    marker_names = MARKER_NAMES
    keypoint_names = KEYPOINT_NAMES
    segment_names = SEGMENT_NAMES
    joint_names = JOINT_NAMES

    def segment_length_m(self, name: str) -> jax.Array:
        """Distance from a segment's origin to its distal joint (``femur_r`` -> HJC to knee centre)."""
        distal = {
            "femur": "tibia", "tibia": "foot", "humerus": "forearm",
        }  # fmt: skip
        stem, side = name[:-2], name[-2:]
        if stem in distal:
            return jnp.linalg.norm(self.joint_offset_m[topo.SEG[distal[stem] + side]])
        if stem == "forearm":
            return jnp.linalg.norm(self.joint_local_m[JOINT_NAMES.index("wrist" + side)])
        raise KeyError(f"no length defined for segment {name!r}")

    def astype(self, dtype) -> BodyModel:
        """The same model with every array cast to ``dtype`` (e.g. ``jnp.float64`` with x64 on)."""
        return jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=dtype), self)


_FIELDS = tuple(f.name for f in dataclasses.fields(BodyModel))
_SHAPES = {
    "joint_offset_m": (topo.NUM_SEGMENTS, 3),
    "joint_const_rad": (topo.NUM_SEGMENTS, 3),
    "marker_local_m": (topo.NUM_MARKERS, 3),
    "keypoint_local_m": (topo.NUM_KEYPOINTS, 3),
    "joint_local_m": (topo.NUM_JOINTS, 3),
    "q_limits_rad": (22, 2),
    "segment_mass_kg": (topo.NUM_SEGMENTS,),
    "segment_com_local_m": (topo.NUM_SEGMENTS, 3),
    "height_m": (),
    "mass_kg": (),
}


def make_model(arrays: dict, dtype=jnp.float32) -> BodyModel:
    """Build a :class:`BodyModel` from a dict of NumPy arrays (shapes checked)."""
    missing = set(_FIELDS) - set(arrays)
    if missing:
        raise ValueError(f"model arrays missing {sorted(missing)}")
    out = {}
    for name in _FIELDS:
        a = np.asarray(arrays[name], dtype=np.float64)
        if a.shape != _SHAPES[name]:
            raise ValueError(f"{name} has shape {a.shape}, expected {_SHAPES[name]}")
        out[name] = jnp.asarray(a, dtype=dtype)
    return BodyModel(**out)


def default_model(height_m: float = 1.72, mass_kg: float = 70.0) -> BodyModel:
    """The anthropometric model (de Leva 1996 and regressions, :mod:`~humar_jax.body.anthropometry`).

    Float32 arrays; ``model.astype(jnp.float64)`` for float64 work.
    """
    check_subject(height_m, mass_kg)
    arrays = template(height_m, mass_kg)
    arrays["q_limits_rad"] = default_limits_rad()
    arrays["height_m"] = np.float64(height_m)
    arrays["mass_kg"] = np.float64(mass_kg)
    return make_model(arrays)


def to_numpy(model: BodyModel) -> dict[str, np.ndarray]:
    """The model's arrays as float64 NumPy (e.g. to save with ``np.savez``)."""
    return {n: np.array(getattr(model, n), dtype=np.float64) for n in _FIELDS}
