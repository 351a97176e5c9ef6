"""Static topology of the 22-DoF body model: segments, joints, rotation sequences, virtual points.

Everything here is a module constant (Python tuples / NumPy arrays): it decides shapes and the
structure of the kinematic chain, so it is static under ``jax.jit``. The numbers of a subject
(offsets, marker coordinates, limits) live in :class:`humar_jax.body.model.BodyModel`.

Segment frames (neutral pose, all coordinates zero) are aligned with the OpenSim ground frame:
``X`` anterior, ``Y`` superior, ``Z`` to the subject's right, **on both sides** (ISB, Wu et al.
2002/2005: "Z pointing to the right" for left and right segments alike). Every joint rotates its
child by the intrinsic sequence ``R_parent_child = Rz(a) @ Rx(b) @ Ry(c)`` (ISB joint coordinate
systems: first about the proximal segment's medio-lateral Z axis, then about the floating
antero-posterior axis, last about the distal segment's long Y axis). Each of ``a, b, c`` is
either ``sign * q[dof]`` or ``side * const`` (a per-subject constant, e.g. the static knee
varus/torsion, which the 1-DoF knee does not model). The signs make positive values mean flexion,
(shoulder) abduction, (hip) adduction, internal rotation, elbow flexion, pronation, knee flexion
and dorsiflexion; on the left side the ``X`` and ``Y`` signs are negated, which is the mirror
``M R M`` (``M = diag(1, 1, -1)``) of the right side, so a mirrored motion gives equal angles.
"""

from __future__ import annotations

import numpy as np

from humar_jax.body.dofs import DOF_NAMES, dof_index
from humar_jax.skeletons import HALPE26

SEGMENT_NAMES: tuple[str, ...] = (
    "pelvis", "torso",
    "humerus_r", "forearm_r", "humerus_l", "forearm_l",
    "femur_r", "tibia_r", "foot_r", "femur_l", "tibia_l", "foot_l",
)  # fmt: skip
NUM_SEGMENTS = len(SEGMENT_NAMES)
SEG = {n: i for i, n in enumerate(SEGMENT_NAMES)}

#: Parent segment index (-1 for the root); parents precede children.
SEGMENT_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 1, 4, 0, 6, 7, 0, 9, 10)

# Per segment, the (Z, X, Y) slots: (coordinate name or None for a constant, sign).
_R, _L = +1, -1
_SLOTS: dict[str, tuple[tuple[str | None, int], ...]] = {
    "torso": (("lumbar_flexion", -1), (None, +1), ("lumbar_rotation", +1)),
}
for _s, _side in (("r", _R), ("l", _L)):
    _SLOTS[f"humerus_{_s}"] = ((f"shoulder_flexion_{_s}", +1), (f"shoulder_abduction_{_s}", -_side),
                              (f"shoulder_rotation_{_s}", _side))
    _SLOTS[f"forearm_{_s}"] = ((f"elbow_flexion_{_s}", +1), (None, _side), (f"forearm_pronation_{_s}", _side))
    _SLOTS[f"femur_{_s}"] = ((f"hip_flexion_{_s}", +1), (f"hip_adduction_{_s}", _side),
                            (f"hip_rotation_{_s}", _side))
    _SLOTS[f"tibia_{_s}"] = ((f"knee_flexion_{_s}", -1), (None, _side), (None, _side))
    _SLOTS[f"foot_{_s}"] = ((f"ankle_dorsiflexion_{_s}", +1), (None, _side), (None, _side))

#: ``(S, 3)`` coordinate index of each (Z, X, Y) slot, -1 where the slot is a subject constant.
SLOT_DOF = np.full((NUM_SEGMENTS, 3), -1, dtype=np.int32)
#: ``(S, 3)`` sign of each slot (the mirror sign for constants).
SLOT_SIGN = np.zeros((NUM_SEGMENTS, 3), dtype=np.float64)
for _name, _slots in _SLOTS.items():
    for _k, (_dof, _sign) in enumerate(_slots):
        SLOT_DOF[SEG[_name], _k] = -1 if _dof is None else dof_index(_dof)
        SLOT_SIGN[SEG[_name], _k] = _sign
assert sorted(SLOT_DOF[SLOT_DOF >= 0].tolist()) == list(range(len(DOF_NAMES)))

#: Side of each segment: +1 right, -1 left, 0 central (pelvis, torso).
SEGMENT_SIDE = np.array([0, 0, 1, 1, -1, -1, 1, 1, 1, -1, -1, -1], dtype=np.float64)

# The 43 OpenCap marker-augmenter markers, in the order of Pose2Sim's ``*_LSTM.trc`` (35 lower-body
# then 8 upper-body), with the segment each is rigidly attached to.
_MARKERS: tuple[tuple[str, str], ...] = (
    ("r.ASIS_study", "pelvis"), ("L.ASIS_study", "pelvis"), ("r.PSIS_study", "pelvis"), ("L.PSIS_study", "pelvis"),
    ("r_knee_study", "femur_r"), ("r_mknee_study", "femur_r"), ("r_ankle_study", "tibia_r"),
    ("r_mankle_study", "tibia_r"), ("r_toe_study", "foot_r"), ("r_5meta_study", "foot_r"), ("r_calc_study", "foot_r"),
    ("L_knee_study", "femur_l"), ("L_mknee_study", "femur_l"), ("L_ankle_study", "tibia_l"),
    ("L_mankle_study", "tibia_l"), ("L_toe_study", "foot_l"), ("L_calc_study", "foot_l"), ("L_5meta_study", "foot_l"),
    ("r_shoulder_study", "torso"), ("L_shoulder_study", "torso"), ("C7_study", "torso"),
    ("r_thigh1_study", "femur_r"), ("r_thigh2_study", "femur_r"), ("r_thigh3_study", "femur_r"),
    ("L_thigh1_study", "femur_l"), ("L_thigh2_study", "femur_l"), ("L_thigh3_study", "femur_l"),
    ("r_sh1_study", "tibia_r"), ("r_sh2_study", "tibia_r"), ("r_sh3_study", "tibia_r"),
    ("L_sh1_study", "tibia_l"), ("L_sh2_study", "tibia_l"), ("L_sh3_study", "tibia_l"),
    ("RHJC_study", "pelvis"), ("LHJC_study", "pelvis"),
    ("r_lelbow_study", "humerus_r"), ("r_melbow_study", "humerus_r"),
    ("r_lwrist_study", "forearm_r"), ("r_mwrist_study", "forearm_r"),
    ("L_lelbow_study", "humerus_l"), ("L_melbow_study", "humerus_l"),
    ("L_lwrist_study", "forearm_l"), ("L_mwrist_study", "forearm_l"),
)  # fmt: skip
MARKER_NAMES: tuple[str, ...] = tuple(n for n, _ in _MARKERS)
MARKER_SEGMENT = np.array([SEG[s] for _, s in _MARKERS], dtype=np.int32)
NUM_MARKERS = len(MARKER_NAMES)
assert NUM_MARKERS == 43
LOWER_MARKERS = MARKER_NAMES[:35]
UPPER_MARKERS = MARKER_NAMES[35:]

_KP_SEG = {
    "Nose": "torso", "LEye": "torso", "REye": "torso", "LEar": "torso", "REar": "torso",
    "LShoulder": "torso", "RShoulder": "torso", "LElbow": "humerus_l", "RElbow": "humerus_r",
    "LWrist": "forearm_l", "RWrist": "forearm_r", "LHip": "pelvis", "RHip": "pelvis",
    "LKnee": "femur_l", "RKnee": "femur_r", "LAnkle": "tibia_l", "RAnkle": "tibia_r",
    "Head": "torso", "Neck": "torso", "Hip": "pelvis",
    "LBigToe": "foot_l", "RBigToe": "foot_r", "LSmallToe": "foot_l", "RSmallToe": "foot_r",
    "LHeel": "foot_l", "RHeel": "foot_r",
}  # fmt: skip
#: The 26 HALPE26 keypoints, in ``humar_jax.skeletons.HALPE26`` order.
KEYPOINT_NAMES: tuple[str, ...] = HALPE26.names
KEYPOINT_SEGMENT = np.array([SEG[_KP_SEG[n]] for n in KEYPOINT_NAMES], dtype=np.int32)
NUM_KEYPOINTS = len(KEYPOINT_NAMES)

#: Joint centres reported by FK, with the segment they are fixed in (each is that segment's
#: origin, except the wrist: the distal end of the forearm).
JOINT_NAMES: tuple[str, ...] = (
    "lumbar", "shoulder_r", "elbow_r", "wrist_r", "shoulder_l", "elbow_l", "wrist_l",
    "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l",
)  # fmt: skip
JOINT_SEGMENT = np.array(
    [SEG[s] for s in ("torso", "humerus_r", "forearm_r", "forearm_r", "humerus_l", "forearm_l", "forearm_l",
                      "femur_r", "tibia_r", "foot_r", "femur_l", "tibia_l", "foot_l")],
    dtype=np.int32,
)
NUM_JOINTS = len(JOINT_NAMES)

#: Skeleton edges between joint centres for drawing (joint name pairs).
BONES: tuple[tuple[str, str], ...] = (
    ("lumbar", "hip_r"), ("lumbar", "hip_l"), ("hip_r", "hip_l"),
    ("hip_r", "knee_r"), ("knee_r", "ankle_r"), ("hip_l", "knee_l"), ("knee_l", "ankle_l"),
    ("lumbar", "shoulder_r"), ("lumbar", "shoulder_l"), ("shoulder_r", "shoulder_l"),
    ("shoulder_r", "elbow_r"), ("elbow_r", "wrist_r"), ("shoulder_l", "elbow_l"), ("elbow_l", "wrist_l"),
)  # fmt: skip

def marker_index(name: str) -> int:
    try:
        return MARKER_NAMES.index(name)
    except ValueError:
        raise KeyError(f"unknown marker {name!r}; the model has {', '.join(MARKER_NAMES)}") from None


def mirror_marker_name(name: str) -> str:
    """``r_knee_study`` <-> ``L_knee_study``, ``r.ASIS_study`` <-> ``L.ASIS_study``, ``RHJC`` <-> ``LHJC``."""
    for a, b in (("r.", "L."), ("r_", "L_"), ("RHJC", "LHJC")):
        if name.startswith(a):
            return b + name[len(a):]
        if name.startswith(b):
            return a + name[len(b):]
    return name


def mirror_keypoint_name(name: str) -> str:
    if name[0] in "LR" and name[1:2].isupper():
        return {"L": "R", "R": "L"}[name[0]] + name[1:]
    return name


#: Index permutations that swap left and right points (for mirrored-motion tests and augmentation).
MARKER_MIRROR = np.array([MARKER_NAMES.index(mirror_marker_name(n)) for n in MARKER_NAMES], dtype=np.int32)
KEYPOINT_MIRROR = np.array([KEYPOINT_NAMES.index(mirror_keypoint_name(n)) for n in KEYPOINT_NAMES], dtype=np.int32)
SEGMENT_MIRROR = np.array(
    [SEGMENT_NAMES.index(n[:-1] + {"r": "l", "l": "r"}[n[-1]]) if n[-2:] in ("_r", "_l") else i
     for i, n in enumerate(SEGMENT_NAMES)], dtype=np.int32,
)  # fmt: skip
JOINT_MIRROR = np.array(
    [JOINT_NAMES.index(n[:-1] + {"r": "l", "l": "r"}[n[-1]]) if n[-2:] in ("_r", "_l") else i
     for i, n in enumerate(JOINT_NAMES)], dtype=np.int32,
)  # fmt: skip
