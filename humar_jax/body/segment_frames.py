"""ISB segment frames from markers, and joint angles computed directly from them (no IK).

Every frame is ``X`` anterior, ``Y`` proximal (superior), ``Z`` to the subject's right, on both
sides (Wu et al. 2002, 2005). Constructions, with ``mid(a, b)`` the midpoint:

* **pelvis**: origin mid-ASIS; ``Z`` = LASIS -> RASIS; ``X`` = mid-PSIS -> mid-ASIS made
  orthogonal to ``Z``; ``Y = Z x X``.
* **torso** (with the head): origin L5/S1 (a pelvis point of the model); ``Y`` towards
  ``mid(C7, mid-acromion)`` (standing in for ISB's mid(IJ, C7), no sternum markers exist);
  ``Z`` the acromion line made orthogonal to ``Y``.
* **humerus**: origin glenohumeral centre (a torso point of the model); ``Y`` = elbow centre
  (mid-epicondyles) -> GH; ``Z`` the epicondyle line (medial -> lateral on the right, lateral ->
  medial on the left: always to the right) made orthogonal.
* **forearm**: origin elbow centre; ``Y`` = wrist centre (mid-styloids) -> elbow centre; ``Z`` the
  ulnar -> radial styloid line (right side; reversed on the left), i.e. ``X`` normal to the plane of
  the styloids and the elbow centre (ISB). Zero pronation = palm anterior.
* **femur**: origin hip joint centre (a pelvis point of the model); ``Y`` = knee centre
  (mid-epicondyles) -> HJC; ``Z`` the epicondyle line.
* **tibia**: origin knee centre; ``Y`` = ankle centre (mid-malleoli) -> knee centre; ``Z`` the
  malleolus line.
* **foot**: origin ankle centre; ``Y`` normal to the plane (calc, toe, 5th metatarsal), upwards;
  ``X`` = calc -> toe made orthogonal to ``Y``; ``Z = X x Y``.

``angles_from_markers`` decomposes parent-to-child rotations with the model's Z-X-Y sequence
(:mod:`~humar_jax.body.topology`), giving the root and all 22 coordinates analytically: an
independent route to ``q`` (for tests and initialisation). All functions broadcast over leading
axes and are NaN-safe in the gradient.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from humar_jax.body import topology as topo
from humar_jax.body.rotations import decompose_zxy
from humar_jax.conventions import C_WORLD_YUP
from humar_jax.body.model import BodyModel
from humar_jax.precision import full_f32

_EPS = 1e-12


def unit(v: jax.Array) -> jax.Array:
    """``v / |v|`` along the last axis, with a gradient-safe (double-``where``) zero guard."""
    n2 = jnp.sum(v * v, axis=-1, keepdims=True)
    ok = n2 > _EPS
    n = jnp.sqrt(jnp.where(ok, n2, 1.0))
    return jnp.where(ok, v / n, 0.0)


def frame_y_z(y_dir: jax.Array, z_hint: jax.Array) -> jax.Array:
    """``(..., 3, 3)`` frame with ``Y`` along ``y_dir``, ``X = Y x z_hint``, ``Z = X x Y``."""
    y = unit(y_dir)
    x = unit(jnp.cross(y, z_hint))
    z = jnp.cross(x, y)
    return jnp.stack([x, y, z], axis=-1)


def frame_z_x(z_dir: jax.Array, x_hint: jax.Array) -> jax.Array:
    """``(..., 3, 3)`` frame with ``Z`` along ``z_dir``, ``X`` = ``x_hint`` orthogonalised, ``Y = Z x X``."""
    z = unit(z_dir)
    x = unit(x_hint - jnp.sum(x_hint * z, -1, keepdims=True) * z)
    y = jnp.cross(z, x)
    return jnp.stack([x, y, z], axis=-1)


def frame_y_x(y_dir: jax.Array, x_hint: jax.Array) -> jax.Array:
    """``(..., 3, 3)`` frame with ``Y`` along ``y_dir``, ``X`` = ``x_hint`` orthogonalised, ``Z = X x Y``."""
    y = unit(y_dir)
    x = unit(x_hint - jnp.sum(x_hint * y, -1, keepdims=True) * y)
    z = jnp.cross(x, y)
    return jnp.stack([x, y, z], axis=-1)


def _mid(a, b):
    return 0.5 * (a + b)


def _m(markers: jax.Array, name: str) -> jax.Array:
    return markers[..., topo.marker_index(name), :]


def _apply(R, o, local):
    return o + jnp.einsum("...ij,...j->...i", R, local)


def pelvis_frame(markers: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(R (..., 3, 3), origin (..., 3))`` of the pelvis from the four ASIS/PSIS markers."""
    ra, la = _m(markers, "r.ASIS_study"), _m(markers, "L.ASIS_study")
    rp, lp = _m(markers, "r.PSIS_study"), _m(markers, "L.PSIS_study")
    o = _mid(ra, la)
    return frame_z_x(ra - la, o - _mid(rp, lp)), o


def torso_frame(markers: jax.Array, lumbar_world: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Torso frame from C7, both acromions and the L5/S1 centre ``lumbar_world (..., 3)``."""
    ra, la, c7 = _m(markers, "r_shoulder_study"), _m(markers, "L_shoulder_study"), _m(markers, "C7_study")
    top = _mid(c7, _mid(ra, la))
    return frame_y_z(top - lumbar_world, ra - la), lumbar_world


def _limb(origin, distal_a, distal_b, side: int):
    """Long-axis frame: ``Y`` from mid(distal) to origin, ``Z`` along a - b (right) / b - a (left)."""
    centre = _mid(distal_a, distal_b)
    z_hint = (distal_a - distal_b) * side
    return frame_y_z(origin - centre, z_hint), centre


def foot_frame(markers: jax.Array, ankle_centre: jax.Array, s: str) -> tuple[jax.Array, jax.Array]:
    """Foot frame from calc, toe and 5th metatarsal (``s`` = ``"r"`` or ``"L"``)."""
    calc, toe, meta = _m(markers, f"{s}_calc_study"), _m(markers, f"{s}_toe_study"), _m(markers, f"{s}_5meta_study")
    side = 1.0 if s == "r" else -1.0
    normal = side * jnp.cross(meta - calc, toe - calc)
    return frame_y_x(normal, toe - calc), ankle_centre


@full_f32
def segment_frames(markers_world_m: jax.Array, model: BodyModel) -> tuple[jax.Array, jax.Array]:
    """ISB frames of all segments from the 43 markers.

    Args:
        markers_world_m: ``(..., 43, 3)`` in ``MARKER_NAMES`` order.
        model: supplies the points that are not markers: L5/S1 and the hip joint centres in the
            pelvis frame, the glenohumeral centres in the torso frame (``model.joint_offset_m``).

    Returns:
        ``R_world_segment (..., S, 3, 3)``, ``origin_world_m (..., S, 3)``.
    """
    mk = jnp.asarray(markers_world_m)
    assert mk.shape[-2:] == (topo.NUM_MARKERS, 3), f"markers must be (..., 43, 3), got {mk.shape}"
    off = model.joint_offset_m.astype(mk.dtype)
    R = [None] * topo.NUM_SEGMENTS
    o = [None] * topo.NUM_SEGMENTS
    S = topo.SEG
    R[0], o[0] = pelvis_frame(mk)
    R[1], o[1] = torso_frame(mk, _apply(R[0], o[0], off[S["torso"]]))
    for r, s, side in (("r", "r", 1.0), ("l", "L", -1.0)):
        gh = _apply(R[1], o[1], off[S[f"humerus_{r}"]])
        R[S[f"humerus_{r}"]], elbow = _limb(gh, _m(mk, f"{s}_lelbow_study"), _m(mk, f"{s}_melbow_study"), side)
        o[S[f"humerus_{r}"]] = gh
        R[S[f"forearm_{r}"]], _ = _limb(elbow, _m(mk, f"{s}_lwrist_study"), _m(mk, f"{s}_mwrist_study"), side)
        o[S[f"forearm_{r}"]] = elbow
        hjc = _apply(R[0], o[0], off[S[f"femur_{r}"]])
        R[S[f"femur_{r}"]], knee = _limb(hjc, _m(mk, f"{s}_knee_study"), _m(mk, f"{s}_mknee_study"), side)
        o[S[f"femur_{r}"]] = hjc
        R[S[f"tibia_{r}"]], ankle = _limb(knee, _m(mk, f"{s}_ankle_study"), _m(mk, f"{s}_mankle_study"), side)
        o[S[f"tibia_{r}"]] = knee
        R[S[f"foot_{r}"]], o[S[f"foot_{r}"]] = foot_frame(mk, ankle, s)
    return jnp.stack(R, axis=-3), jnp.stack(o, axis=-2)


def relative_angles(R_world_segment: jax.Array) -> jax.Array:
    """``(..., S, 3)`` Z-X-Y angles of every segment relative to its parent (row 0: the pelvis in
    the OpenSim ground frame)."""
    C = jnp.asarray(C_WORLD_YUP, dtype=R_world_segment.dtype)
    parents = list(topo.SEGMENT_PARENTS)
    R_par = jnp.concatenate(
        [jnp.broadcast_to(C, R_world_segment[..., :1, :, :].shape), R_world_segment[..., parents[1:], :, :]], axis=-3
    )
    R_rel = jnp.swapaxes(R_par, -1, -2) @ R_world_segment
    return decompose_zxy(R_rel)


def _wrap(a: jax.Array) -> jax.Array:
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def _violation(q: jax.Array, lim: jax.Array) -> jax.Array:
    return jnp.maximum(lim[..., 0] - q, 0.0) + jnp.maximum(q - lim[..., 1], 0.0)


def angles_from_frames(
    R_world_segment: jax.Array, origin_world_m: jax.Array, q_limits_rad: jax.Array | None = None
) -> tuple[jax.Array, jax.Array]:
    """``(root (..., 6), q_rad (..., 22))`` from segment frames (``segment_frames`` or FK).

    A Z-X-Y rotation has two angle sets, ``(a, b, c)`` and ``(a + pi, pi - b, c + pi)``; the
    decomposition returns the one with ``|b| <= pi/2``. With ``q_limits_rad (22, 2)`` the shoulders
    and hips take the other set where it lies within the limits and the first does not (shoulder
    abduction past 90 deg).
    """
    ang = relative_angles(R_world_segment)  # (..., S, 3)
    C = jnp.asarray(C_WORLD_YUP, dtype=origin_world_m.dtype)
    t_ground = jnp.einsum("ji,...j->...i", C, origin_world_m[..., 0, :])
    root = jnp.concatenate([t_ground, ang[..., 0, :]], axis=-1)
    alt = jnp.stack(
        [_wrap(ang[..., 0] + jnp.pi), jnp.where(ang[..., 1] >= 0, jnp.pi, -jnp.pi) - ang[..., 1], _wrap(ang[..., 2] + jnp.pi)],
        axis=-1,
    )
    q = _to_q(ang)
    if q_limits_rad is None:
        return root, q
    q_alt = _to_q(alt)
    lim = jnp.asarray(q_limits_rad, dtype=q.dtype)
    for seg in ("humerus_r", "humerus_l", "femur_r", "femur_l"):
        idx = topo.SLOT_DOF[topo.SEG[seg]]
        v0 = jnp.sum(_violation(q[..., idx], lim[idx]), axis=-1, keepdims=True)
        v1 = jnp.sum(_violation(q_alt[..., idx], lim[idx]), axis=-1, keepdims=True)
        q = q.at[..., idx].set(jnp.where(v1 < v0, q_alt[..., idx], q[..., idx]))
    return root, q


_FLAT_DOF = topo.SLOT_DOF.reshape(-1)
_ORDER = [int((_FLAT_DOF == d).nonzero()[0][0]) for d in range(22)]
_ORDER_SIGN = topo.SLOT_SIGN.reshape(-1)[_ORDER]


def _to_q(ang: jax.Array) -> jax.Array:
    """``(..., S, 3)`` slot angles -> ``(..., 22)`` coordinates (``DOF_NAMES`` order)."""
    return ang.reshape(ang.shape[:-2] + (-1,))[..., _ORDER] * jnp.asarray(_ORDER_SIGN, dtype=ang.dtype)


@full_f32
def angles_from_markers(markers_world_m: jax.Array, model: BodyModel) -> tuple[jax.Array, jax.Array]:
    """Root and joint angles computed analytically from the 43 markers (ISB frames, no fitting).

    Args:
        markers_world_m: ``(..., 43, 3)`` Z-up world, ``MARKER_NAMES`` order.
        model: the subject (its pelvis-fixed L5/S1 and HJCs and torso-fixed GH centres are used).

    Returns:
        ``root (..., 6)`` (OpenSim pelvis coordinates), ``q_rad (..., 22)`` (``DOF_NAMES`` order).
        Of the two Euler solutions of a shoulder or hip, the one within ``model.q_limits_rad``.
        For the 1-DoF knee and ankle and the elbow's carrying angle, the rotations the model does
        not have are dropped (their values in the static frame are ``model.joint_const_rad``).
    """
    R, o = segment_frames(markers_world_m, model)
    return angles_from_frames(R, o, model.q_limits_rad)


segment_frames_jit = jax.jit(segment_frames)
angles_from_markers_jit = jax.jit(angles_from_markers)
