"""The ink the pen leaves on the board: contact flags -> strokes in board-plane coordinates.

A sample inks when the pen touches the board: either the pen-tip/board contact that C MuJoCo
detected (:func:`humar_jax.robot.scene.pen_board_contact`, what :func:`humar_jax.robot.control.simulate`
records) or, where no contact list is at hand (MJX, a replayed trajectory), the tip site within
``threshold_m`` of the board plane (:func:`contact_from_height`; the default 0.5 mm). The ink point
is the tip site's position projected on the board plane, ``(x, y)`` in the board frame (metres; the
frame is defined in :mod:`humar_jax.robot.scene`). A stroke is a maximal run of consecutive inking
samples; wiping the board (the PEN_UP command) removes every stroke made before it.
"""

from __future__ import annotations

import numpy as np

from humar_jax.errors import ConfigError

#: Tip-site height above the board (m) at or below which :func:`contact_from_height` calls it contact.
DEFAULT_CONTACT_THRESHOLD_M = 5e-4


def contact_from_height(h_m: np.ndarray, threshold_m: float = DEFAULT_CONTACT_THRESHOLD_M) -> np.ndarray:
    """``(T,)`` bool: the tip site's height above the board plane ``h_m (T,)`` is <= ``threshold_m``."""
    if not threshold_m >= 0:
        raise ConfigError(f"contact threshold must be >= 0 m, got {threshold_m}")
    return np.asarray(h_m, dtype=float) <= threshold_m


def ink_strokes(p_board_m: np.ndarray, in_contact: np.ndarray, cleared: np.ndarray | None = None,
                min_points: int = 1) -> list[np.ndarray]:
    """The strokes on the board at the end of a trajectory.

    ``p_board_m (T, 2)`` (or ``(T, 3)``, the height is dropped): tip positions in board-plane
    coordinates; ``in_contact (T,)`` bool; ``cleared (T,)`` bool, optional: the board is wiped at
    those samples (before the sample's own ink). Returns a list of ``(n_i, 2)`` arrays in time
    order, one per run of contact after the last wipe, runs shorter than ``min_points`` dropped.
    """
    p = np.asarray(p_board_m, dtype=float)
    c = np.asarray(in_contact, dtype=bool)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or c.shape != (p.shape[0],):
        raise ConfigError(f"ink_strokes expects p_board_m (T, 2) and in_contact (T,), got {p.shape} and {c.shape}")
    start = 0
    if cleared is not None:
        w = np.asarray(cleared, dtype=bool)
        if w.shape != c.shape:
            raise ConfigError(f"ink_strokes: cleared must be (T,) like in_contact, got {w.shape}")
        if w.any():
            start = int(np.flatnonzero(w)[-1])
    c = c.copy()
    c[:start] = False
    edges = np.diff(np.r_[0, c.astype(np.int8), 0])
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [p[b:e, :2].copy() for b, e in zip(begins, ends) if e - b >= max(1, min_points)]
