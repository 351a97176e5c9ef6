"""Per-frame CSV of triangulated keypoints (world frame, Z up, metres), written and read back.

Layout: comment lines starting with ``#`` (what the file holds), one header row, then one row per
frame::

    frame,time_s,RHip_x_m,RHip_y_m,RHip_z_m,RHip_valid,RHip_reproj_px,RKnee_x_m,...

``valid`` is 0/1; invalid keypoints have empty coordinate and error cells (read back as NaN).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humar_jax.errors import InputFileError
from humar_jax.safe_io import atomic_write, check_input_file

_FIELDS = ("x_m", "y_m", "z_m", "valid", "reproj_px")


@dataclass(frozen=True)
class KeypointTable:
    """Per-frame keypoints.

    Attributes:
        names: ``(K,)`` keypoint names.
        frame_numbers: ``(T,)`` ints; ``time_s``: ``(T,)``.
        p_world_m: ``(T, K, 3)`` world Z-up metres, NaN where invalid.
        valid: ``(T, K)`` bool; ``reproj_px``: ``(T, K)`` mean reprojection error, NaN if invalid.
    """

    names: tuple[str, ...]
    frame_numbers: np.ndarray
    time_s: np.ndarray
    p_world_m: np.ndarray
    valid: np.ndarray
    reproj_px: np.ndarray


def _cell(x: float) -> str:
    return "" if not math.isfinite(x) else repr(float(x))


def write_keypoints_csv(path: str | Path, table: KeypointTable) -> Path:
    """Write ``table`` to ``path`` (parent folders created)."""
    path = Path(path)
    T, K = table.valid.shape
    p = np.asarray(table.p_world_m, float)
    assert p.shape == (T, K, 3), f"p_world_m must be ({T}, {K}, 3), got {p.shape}"
    assert len(table.names) == K and table.frame_numbers.shape == (T,) and table.time_s.shape == (T,)
    with atomic_write(path, newline="") as fh:
        fh.write("# humar-jax triangulated keypoints: world frame (Z up), metres; "
                 "valid 0/1; reproj_px = mean reprojection error over the views used\n")
        w = csv.writer(fh)
        w.writerow(["frame", "time_s"] + [f"{n}_{f}" for n in table.names for f in _FIELDS])
        for t in range(T):
            row = [str(int(table.frame_numbers[t])), repr(float(table.time_s[t]))]
            for k in range(K):
                ok = bool(table.valid[t, k])
                xyz = p[t, k] if ok else (math.nan,) * 3
                row += [_cell(xyz[0]), _cell(xyz[1]), _cell(xyz[2]), "1" if ok else "0",
                        _cell(float(table.reproj_px[t, k])) if ok else ""]
            w.writerow(row)
    return path


def read_keypoints_csv(path: str | Path) -> KeypointTable:
    """Read a file written by :func:`write_keypoints_csv`; :class:`InputFileError` when malformed."""
    path = Path(path)
    check_input_file(path, "CSV file")
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines:
        raise InputFileError(f"{path} is empty: no header row")
    rows = list(csv.reader(lines))
    header = rows[0]
    if header[:2] != ["frame", "time_s"] or (len(header) - 2) % len(_FIELDS):
        raise InputFileError(f"{path}: not a humar keypoint CSV (header must start with frame,time_s "
                             "and hold 5 columns per keypoint)")
    K = (len(header) - 2) // len(_FIELDS)
    names = []
    for k in range(K):
        cols = header[2 + 5 * k: 7 + 5 * k]
        name = cols[0][: -len("_x_m")]
        if [f"{name}_{f}" for f in _FIELDS] != cols:
            raise InputFileError(f"{path}: unexpected columns {cols} for keypoint {k}")
        names.append(name)
    body = rows[1:]
    T = len(body)
    data = np.full((T, len(header)), np.nan)
    for i, r in enumerate(body, start=2):
        if len(r) != len(header):
            raise InputFileError(f"{path}: row {i} has {len(r)} cells, the header {len(header)} (truncated?)")
        try:
            data[i - 2] = [float(c) if c.strip() else np.nan for c in r]
        except ValueError:
            raise InputFileError(f"{path}: row {i} holds a non-numeric cell") from None
    per = data[:, 2:].reshape(T, K, 5)
    return KeypointTable(
        names=tuple(names),
        frame_numbers=data[:, 0].astype(np.int64),
        time_s=data[:, 1],
        p_world_m=per[..., :3],
        valid=per[..., 3] > 0.5,
        reproj_px=per[..., 4],
    )
