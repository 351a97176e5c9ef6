"""The model's 22 joint coordinates: names and order (the contract shared by IK, .mot files,
the synthetic dataset and the recogniser).

``q_rad`` vectors are ordered as ``DOF_NAMES``: lumbar flexion and axial rotation, then the ten
right-side coordinates, then the ten left-side ones. The free root (pelvis translation and
orientation) is separate and not counted. Names match the OpenSim ``.mot`` columns this project
writes, so ``DOF_NAMES`` is also the column order after the six pelvis columns.
"""

from __future__ import annotations

import numpy as np

LUMBAR = ("lumbar_flexion", "lumbar_rotation")
SIDE = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "hip_flexion",
    "hip_adduction",
    "hip_rotation",
    "knee_flexion",
    "ankle_dorsiflexion",
)
DOF_NAMES: tuple[str, ...] = LUMBAR + tuple(f"{n}_r" for n in SIDE) + tuple(f"{n}_l" for n in SIDE)
NUM_DOFS = len(DOF_NAMES)
assert NUM_DOFS == 22

ROOT_NAMES = ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list", "pelvis_rotation")


def dof_index(name: str) -> int:
    try:
        return DOF_NAMES.index(name)
    except ValueError:
        raise KeyError(f"unknown coordinate {name!r}; the model has {', '.join(DOF_NAMES)}") from None


def dof_indices(names) -> np.ndarray:
    return np.array([dof_index(n) for n in names], dtype=np.int32)


_UPPER = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "forearm_pronation")
_LOWER = ("hip_flexion", "hip_adduction", "hip_rotation", "knee_flexion", "ankle_dorsiflexion")

#: Trunk + lower-limb coordinates (12): the features of the lower-body (motion) classifier.
LOWER_BODY = LUMBAR + tuple(f"{n}_{s}" for s in "rl" for n in _LOWER)
#: Trunk + upper-limb coordinates (12).
UPPER_BODY = LUMBAR + tuple(f"{n}_{s}" for s in "rl" for n in _UPPER)


def _mirror_name(name: str) -> str:
    stem, side = name[:-2], name[-2:]
    return stem + {"_r": "_l", "_l": "_r"}[side] if side in ("_r", "_l") else name


#: Index permutation mapping a right/left mirrored motion's coordinates onto each other.
MIRROR_PERMUTATION = np.array([dof_index(_mirror_name(n)) for n in DOF_NAMES], dtype=np.int32)
