"""Physiological joint limits of the 22 coordinates, with their sources.

Ranges are active ranges of motion of healthy adults, in the model's sign convention
(``docs/conventions.md``: flexion, shoulder abduction, hip adduction, internal rotation, elbow
flexion, pronation, knee flexion and dorsiflexion positive; identical on both sides).

Sources:

* **AAOS**: American Academy of Orthopaedic Surgeons, *Joint Motion: Method of Measuring and
  Recording* (1965), the normative table reproduced by Soucie et al. (2011).
* **Soucie 2011**: J. M. Soucie et al., "Range of motion measurements: reference values and a
  database for comparison studies", *Haemophilia* 17(3):500-507, 2011 (674 healthy subjects).
* **OpenSim**: the coordinate ranges of the gait models (gait2392, LaiArnold2017), used where the
  model's frame definitions put everyday poses past a clinical end point (stated per row).

The forearm's zero is the ISB anatomical position (palm anterior, i.e. about full supination); the
clinical mid-position (thumb anterior) is ``forearm_pronation = 90 deg`` here, so AAOS pronation 80
deg / supination 80-90 deg map to about [0, 170] deg.
"""

from __future__ import annotations

import numpy as np

from humar_jax.body.dofs import DOF_NAMES, SIDE

#: (lower, upper) in degrees and the source, per side-independent coordinate stem.
LIMITS_DEG: dict[str, tuple[float, float, str]] = {
    "lumbar_flexion": (-30.0, 80.0, "AAOS thoracolumbar flexion 80 / extension 25 (lower -30: the "
                       "torso frame from C7/acromions leans ~10 deg back of the pelvis in standing)"),
    "lumbar_rotation": (-45.0, 45.0, "AAOS thoracolumbar rotation 45 each way"),
    "shoulder_flexion": (-60.0, 180.0, "AAOS shoulder flexion 180 / extension 60"),
    "shoulder_abduction": (-50.0, 180.0, "AAOS shoulder abduction 180 / adduction 50"),
    "shoulder_rotation": (-90.0, 70.0, "AAOS shoulder internal rotation 70 / external rotation 90"),
    "elbow_flexion": (-5.0, 150.0, "AAOS elbow flexion 150; Soucie 2011 hyperextension of a few deg"),
    "forearm_pronation": (-10.0, 170.0, "AAOS pronation 80 / supination 80 about the thumb-anterior "
                          "mid-position (90 here); lower -10 so the anatomical zero lies inside"),
    "hip_flexion": (-30.0, 120.0, "AAOS hip flexion 120 / extension 30 (= OpenSim gait2392 range)"),
    "hip_adduction": (-45.0, 30.0, "AAOS hip abduction 45 / adduction 30"),
    "hip_rotation": (-45.0, 45.0, "AAOS hip internal 45 / external 45"),
    "knee_flexion": (-10.0, 140.0, "AAOS knee flexion 135 (Soucie 2011 up to ~140); 10 deg "
                     "hyperextension as OpenSim gait2392"),
    "ankle_dorsiflexion": (-50.0, 50.0, "AAOS plantarflexion 50; upper 50 as OpenSim "
                           "LaiArnoldModified2017 (OpenCap's model, ankle_angle +/-50 deg, clamped): our "
                           "zero is the ISB foot frame (calc-toe line), which reads 4-13 deg more "
                           "dorsiflexed than OpenSim's neutral foot, and loaded dorsiflexion (lunge, "
                           "late stance) passes AAOS' active 20 deg"),
}


def _stem(name: str) -> str:
    return name[:-2] if name[-2:] in ("_r", "_l") else name


assert set(LIMITS_DEG) == {"lumbar_flexion", "lumbar_rotation", *SIDE}


def default_limits_deg() -> np.ndarray:
    """``(22, 2)`` (lower, upper) in degrees, in ``DOF_NAMES`` order."""
    return np.array([LIMITS_DEG[_stem(n)][:2] for n in DOF_NAMES], dtype=np.float64)


def default_limits_rad() -> np.ndarray:
    """``(22, 2)`` (lower, upper) in radians, in ``DOF_NAMES`` order."""
    return np.deg2rad(default_limits_deg())


def limit_source(name: str) -> str:
    """The source note of one coordinate's range (``"knee_flexion_r"`` -> its AAOS/OpenSim note)."""
    return LIMITS_DEG[_stem(name)][2]
