"""The project's frames, axes, rotation orders and units, each defined once.

* **World**: right-handed, **Z up**, metres, floor at ``z = 0`` where the floor is known. Radians
  inside the library; degrees only at the edges (OpenSim files, CLI printouts, plots).
* **Y-up files** (OpenSim, Pose2Sim, OpenCap: TRC, MOT, the augmenter's statistics) are mapped to
  the world by one proper rotation, the cyclic permutation :data:`C_WORLD_YUP`:
  ``world (x, y, z) = yup (z, x, y)``; so OpenSim's X (anterior) is world +Y, OpenSim's Y (up) is
  world +Z and OpenSim's Z (right) is world +X.
* **Files with another up axis** (Panoptic and OpenCV camera frames: ``-y``; Z-up calibrations:
  ``+z``) are mapped by :func:`R_world_from_up`, one proper rotation per signed axis (table in
  ``docs/conventions.md``); its ``"+y"`` entry *is* :data:`C_WORLD_YUP`.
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

#: The up axes a file may have, as accepted by :func:`R_world_from_up` (``"y"`` means ``"+y"``).
UP_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")

#: ``p_world = R @ p_file`` for a file whose up axis is the key. Positive axes: the cyclic
#: permutation that brings the axis to world z (``+y`` is :data:`C_WORLD_YUP`, OpenSim's map;
#: ``+z`` the identity). Negative axes: the quarter (half) turn about a horizontal file axis that
#: brings it to world z, keeping the other horizontal axis: ``-y`` maps an OpenCV camera frame
#: (x right, y down, z forward) to world (x right, y forward, z up), ``world = file (x, z, -y)``.
_R_WORLD_FROM_UP = {
    "+x": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),  # world = file (y, z, x)
    "+y": C_WORLD_YUP,  # world = file (z, x, y)
    "+z": np.eye(3),
    "-x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # world = file (z, y, -x)
    "-y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # world = file (x, z, -y)
    "-z": np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),  # world = file (x, -y, -z)
}
for _up, _R in _R_WORLD_FROM_UP.items():  # proper rotations taking the file's up axis to world +z
    assert np.isclose(np.linalg.det(_R), 1.0) and np.allclose(_R @ _R.T, np.eye(3))
    assert np.allclose(_R @ (float(_up[0] + "1") * np.eye(3)["xyz".index(_up[1])]), [0.0, 0.0, 1.0])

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


def canonical_up(up: str) -> str:
    """``"y"``, ``"Y"``, ``"+y"`` -> ``"+y"``; ``"-Y"`` -> ``"-y"``. Raises ``ValueError`` for others."""
    u = str(up).strip().lower()
    u = u if u[:1] in "+-" else "+" + u
    if u not in UP_AXES:
        raise ValueError(f"unknown up axis {up!r}; use one of {', '.join(UP_AXES)} (x, y, z mean +x, +y, +z)")
    return u


def R_world_from_up(up: str) -> np.ndarray:
    """``(3, 3)`` rotation ``p_world = R @ p_file`` for a file whose up axis is ``up`` (see :data:`UP_AXES`)."""
    return _R_WORLD_FROM_UP[canonical_up(up)].copy()


def world_from_file(p_file, up: str):
    """Points ``(..., 3)`` of a file with up axis ``up`` -> Z-up world ``(..., 3)``, same array kind.

    ``"+y"`` is :func:`world_from_yup` and ``"+z"`` returns the points unchanged (exactly)."""
    u = canonical_up(up)
    p = _array(p_file)
    if u == "+z":
        return p
    if u == "+y":
        return world_from_yup(p)
    R = _R_WORLD_FROM_UP[u]
    return p @ (R.T.astype(p.dtype) if isinstance(p, np.ndarray) else R.T)
