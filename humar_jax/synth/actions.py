"""The 17 HUMAR action labels, their four categories and the two per-frame label streams.

Every frame carries two labels (as in the paper's HUMAR-2024): a **lower-body** label (1-7: the
motions and transitory motions) and an **upper-body** label (8-17: ordering and background
actions). Label ids are the paper's (Table I), 1-based; ``LABEL_NAMES[i - 1]`` names label ``i``.
"""

from __future__ import annotations

import numpy as np

LABEL_NAMES: tuple[str, ...] = (
    "standing", "walking", "sitting", "squatting",                       # 1-4 motions
    "standing up", "sitting down", "squatting down",                     # 5-7 transitory motions
    "two arms picking", "right arm picking", "left arm picking", "idle",  # 8-11 ordering actions
    "two thumbs up", "come sign right arm", "come sign left arm",        # 12-14
    "come sign two arms", "stop sign",                                   # 15-16
    "background",                                                        # 17 background actions
)  # fmt: skip
NUM_LABELS = len(LABEL_NAMES)
assert NUM_LABELS == 17

STANDING, WALKING, SITTING, SQUATTING = 1, 2, 3, 4
STANDING_UP, SITTING_DOWN, SQUATTING_DOWN = 5, 6, 7
TWO_ARMS_PICKING, RIGHT_ARM_PICKING, LEFT_ARM_PICKING, IDLE = 8, 9, 10, 11
TWO_THUMBS_UP, COME_RIGHT, COME_LEFT, COME_TWO_ARMS, STOP_SIGN = 12, 13, 14, 15, 16
BACKGROUND = 17

CATEGORIES: dict[str, tuple[int, ...]] = {
    "motions": (1, 2, 3, 4),
    "transitory motions": (5, 6, 7),
    "ordering actions": (8, 9, 10, 11, 12, 13, 14, 15, 16),
    "background actions": (17,),
}
LOWER_LABELS: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7)
UPPER_LABELS: tuple[int, ...] = tuple(range(8, 18))
#: Steady lower-body postures a cue can ask for (transitory labels follow from the grammar).
LOWER_COMMANDS: tuple[int, ...] = (STANDING, WALKING, SITTING, SQUATTING)
#: The paper's confusable trio (two-armed, forearms raised in front, differing in elbow use).
CONFUSABLE: tuple[int, ...] = (TWO_THUMBS_UP, COME_TWO_ARMS, STOP_SIGN)

#: Variants performed under the single "background" label (17); stored per frame as an index.
BACKGROUND_VARIANTS: tuple[str, ...] = (
    "hands on hips", "right hand on hip", "left hand on hip", "crossed arms",
    "right hand under chin", "left hand under chin", "hands behind back",
)  # fmt: skip


def label_name(label: int) -> str:
    if not 1 <= int(label) <= NUM_LABELS:
        raise KeyError(f"label {label} is not in 1..{NUM_LABELS}")
    return LABEL_NAMES[int(label) - 1]


def category_of(label: int) -> str:
    for cat, labels in CATEGORIES.items():
        if int(label) in labels:
            return cat
    raise KeyError(f"label {label} is not in 1..{NUM_LABELS}")


def category_index() -> np.ndarray:
    """``(18,)`` category index (0..3, order of :data:`CATEGORIES`) of every label id (entry 0: -1)."""
    out = -np.ones(NUM_LABELS + 1, dtype=np.int32)
    for ci, labels in enumerate(CATEGORIES.values()):
        out[list(labels)] = ci
    return out
