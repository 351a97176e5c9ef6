"""The project's frames, axes, rotation orders and units, each defined once.

* **World**: right-handed, **Z up**, metres, floor at ``z = 0`` where the floor is known. Radians
  inside the library; degrees only at the edges (OpenSim files, CLI printouts, plots).
* **Y-up files** (OpenSim, Pose2Sim, OpenCap: TRC, MOT, the augmenter's statistics) are mapped to
  the world by one proper rotation, the cyclic permutation :data:`C_WORLD_YUP`:
  ``world (x, y, z) = yup (z, x, y)``; so OpenSim's X (anterior) is world +Y, OpenSim's Y (up) is
  world +Z and OpenSim's Z (right) is world +X.
* **Rotation order**: every joint of the body model and the pelvis use intrinsic Z-X-Y,
  ``R = Rz(a) @ Rx(b) @ Ry(c)``, which is OpenSim's pelvis ``Rz(tilt) Rx(list) Ry(rotation)``; in
  SciPy's notation :data:`EULER_ORDER` ``= "ZXY"``. The JAX functions are
  :func:`humar_jax.body.rotations.rot_zxy` and its inverse ``decompose_zxy``.

This module is NumPy only (no JAX at import, so file readers stay light); the point maps take
NumPy or JAX arrays ``(..., 3)`` and return the same kind.
"""

from __future__ import annotations

import numpy as np

#: Y-up (OpenSim ground / Pose2Sim TRC) -> Z-up world: ``p_world = C_WORLD_YUP @ p_yup``, i.e.
#: ``world (x, y, z) = yup (z, x, y)``. A proper rotation (det +1), so it maps frames as well.
C_WORLD_YUP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
assert np.isclose(np.linalg.det(C_WORLD_YUP), 1.0)

#: SciPy ``Rotation.from_euler`` order of :func:`rot_zxy` (intrinsic, upper case).
EULER_ORDER = "ZXY"

#: Units a length may come in (TRC ``Units`` header, calibration files) and their size in metres.
LENGTH_UNITS_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}

_YUP_FROM_WORLD_IDX = [1, 2, 0]
_WORLD_FROM_YUP_IDX = [2, 0, 1]


def _array(p):
    return p if hasattr(p, "shape") and hasattr(p, "dtype") else np.asarray(p)


def world_from_yup(p_yup):
    """Y-up points ``(..., 3)`` -> Z-up world ``(..., 3)``: ``world (x, y, z) = yup (z, x, y)``."""
    return _array(p_yup)[..., _WORLD_FROM_YUP_IDX]


def yup_from_world(p_world):
    """Z-up world points ``(..., 3)`` -> Y-up ``(..., 3)``: ``yup (x, y, z) = world (y, z, x)``."""
    return _array(p_world)[..., _YUP_FROM_WORLD_IDX]
