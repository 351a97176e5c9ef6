"""OpenSim motion files (``.mot`` / ``.sto``): read any, write this project's joint angles.

File format (OpenSim 4 "storage", tab separated)::

    Coordinates            <- name (free text)
    version=1
    nRows=T
    nColumns=C             <- counts the time column
    inDegrees=yes          <- rotational columns in degrees (translations always metres)
    endheader
    time    pelvis_tx  ...  <- column labels
    0.0     0.12       ...  <- T rows of C numbers

The reader accepts OpenSim's own files (``walk.mot`` from OpenCap, the Pose2Sim reference
``.mot``; extra header lines before ``endheader`` are ignored) and returns the data as written:
angles stay in the file's unit (``in_degrees`` says which).

The writer stores ``time``, the six pelvis coordinates (:data:`humar_jax.body.dofs.ROOT_NAMES`:
translation in metres in the OpenSim **Y-up** ground, then tilt/list/rotation) and the 22 joint
coordinates (:data:`humar_jax.body.dofs.DOF_NAMES`), angles in degrees, ``inDegrees=yes``: the
coordinate names of the model :func:`humar_jax.body.osim.write_osim` exports, so OpenSim plays the
file on that model as written (``humar ik --osim-out``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humar_jax.body.dofs import DOF_NAMES, NUM_DOFS, ROOT_NAMES
from humar_jax.errors import InputFileError
from humar_jax.safe_io import check_input_file, write_text

#: Column labels written by :func:`write_mot` (after ``time``).
MOT_COLUMNS: tuple[str, ...] = ROOT_NAMES + DOF_NAMES
_ROOT_ANGLE = np.array([False, False, False, True, True, True])


def write_mot(
    path: str | Path,
    time_s: np.ndarray,
    root: np.ndarray,
    q_rad: np.ndarray,
    name: str = "Coordinates",
    model_file: str | Path | None = None,
) -> Path:
    """Write joint angles as an OpenSim ``.mot`` (degrees), atomically (temporary file + rename).

    Args:
        time_s: ``(T,)`` seconds.
        root: ``(T, 6)`` pelvis ``(tx, ty, tz [m, OpenSim Y-up ground], tilt, list, rotation [rad])``.
        q_rad: ``(T, 22)`` joint coordinates in :data:`DOF_NAMES` order, radians.
        model_file: the ``.osim`` this motion drives (:func:`humar_jax.body.osim.write_osim`),
            named in a header line (OpenSim ignores header lines without ``=``).
    NaN values (a frame that failed) are written as ``nan``, which OpenSim reads as NaN.
    """
    path = Path(path)
    t = np.asarray(time_s, dtype=float).reshape(-1)
    root = np.asarray(root, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    n = t.shape[0]
    if root.shape != (n, 6):
        raise ValueError(f"root must be ({n}, 6) to match time_s, got {root.shape}")
    if q.shape != (n, NUM_DOFS):
        raise ValueError(f"q_rad must be ({n}, {NUM_DOFS}) to match time_s, got {q.shape}")
    root_out = np.where(_ROOT_ANGLE, np.degrees(root), root)
    data = np.concatenate([t[:, None], root_out, np.degrees(q)], axis=1)
    header = [
        name,
        "version=1",
        f"nRows={n}",
        f"nColumns={data.shape[1]}",
        "inDegrees=yes",
        "",
        "Units are S.I. units (second, meters, Newtons, ...)",
        "Angles are in degrees; pelvis_tx/ty/tz in metres in the OpenSim (Y-up) ground frame.",
        f"OpenSim model: {Path(model_file).name}" if model_file is not None else
        "OpenSim model: the humar-jax 22-DoF body (export it with humar ik --osim-out MODEL.osim)",
        "",
        "endheader",
        "\t".join(("time",) + MOT_COLUMNS),
    ]
    rows = ["\t".join(f"{v:.8f}" if np.isfinite(v) else "nan" for v in row) for row in data]
    return write_text(path, "\n".join(header + rows) + "\n")


def read_mot(path: str | Path) -> tuple[tuple[str, ...], np.ndarray, bool]:
    """Read an OpenSim ``.mot`` / ``.sto``.

    Returns:
        ``(columns, data, in_degrees)``: the column labels (``columns[0]`` is ``"time"``), the
        ``(nRows, nColumns)`` float array as written, and whether rotations are in degrees.
    Raises:
        InputFileError: missing file, no ``endheader``, mismatched counts, non-numeric or
        truncated rows.
    """
    path = Path(path)
    check_input_file(path, "motion file")
    lines = path.read_text(errors="replace").splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise InputFileError(
            f"{path} is not an OpenSim .mot/.sto file: no 'endheader' line"
        ) from None
    meta: dict[str, str] = {}
    for line in lines[:end]:
        if "=" in line:
            key, _, value = line.partition("=")
            meta[key.strip().lower()] = value.strip()
    in_degrees = meta.get("indegrees", "no").lower().startswith("y")
    body = [line for line in lines[end + 1 :] if line.strip()]
    if not body:
        raise InputFileError(f"{path}: no column labels after 'endheader'")
    columns = tuple(c.strip() for c in body[0].split("\t") if c.strip())
    if len(columns) <= 1 and " " in body[0].strip():  # some writers separate with spaces
        columns = tuple(body[0].split())
    rows = []
    for lineno, line in enumerate(body[1:], start=end + 3):
        cells = line.split()
        if len(cells) != len(columns):
            raise InputFileError(
                f"{path}:{lineno}: row has {len(cells)} values but there are {len(columns)} "
                "columns (truncated or malformed file)"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InputFileError(f"{path}:{lineno}: non-numeric value in a data row") from None
    data = np.asarray(rows, dtype=float).reshape(len(rows), len(columns))
    if "nrows" in meta:
        try:
            n_rows = int(meta["nrows"])
        except ValueError:
            raise InputFileError(f"{path}: malformed header value nRows={meta['nrows']!r}") from None
        if n_rows != len(rows):
            raise InputFileError(
                f"{path}: header says nRows={n_rows} but the file holds {len(rows)} rows "
                "(truncated or malformed file)"
            )
    if "ncolumns" in meta:
        try:
            n_cols = int(meta["ncolumns"])
        except ValueError:
            raise InputFileError(
                f"{path}: malformed header value nColumns={meta['ncolumns']!r}"
            ) from None
        if n_cols != len(columns):
            raise InputFileError(
                f"{path}: header says nColumns={n_cols} but the label line holds {len(columns)}"
            )
    if not rows:
        raise InputFileError(f"{path}: the motion file holds no data rows")
    return columns, data, in_degrees


def mot_column(columns: tuple[str, ...], data: np.ndarray, name: str) -> np.ndarray:
    """``(nRows,)`` column ``name`` of a :func:`read_mot` result (KeyError listing the columns)."""
    try:
        return data[:, columns.index(name)]
    except ValueError:
        raise KeyError(f"column {name!r} not in motion file; it has {', '.join(columns)}") from None


def read_humar_mot(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``.mot`` written by :func:`write_mot` back to ``(time_s (T,), root (T, 6), q_rad (T, 22))``.

    Radians inside; raises :class:`InputFileError` if a column is missing.
    """
    columns, data, in_degrees = read_mot(path)
    missing = [c for c in ("time",) + MOT_COLUMNS if c not in columns]
    if missing:
        raise InputFileError(f"{path}: not a humar-jax joint-angle file; missing columns {missing}")
    idx = [columns.index(c) for c in MOT_COLUMNS]
    vals = data[:, idx]
    scale = np.pi / 180.0 if in_degrees else 1.0
    root = vals[:, :6].copy()
    root[:, 3:] *= scale
    return data[:, columns.index("time")], root, vals[:, 6:] * scale
