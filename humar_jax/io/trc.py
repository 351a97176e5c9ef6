"""TRC marker files (OpenSim / Pose2Sim / OpenCap), read and written.

A TRC is tab separated: a 3-line header (``PathFileType``; the names of the header values; the
values: ``DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame
OrigNumFrames``), then a line of marker names (each followed by two empty cells), a line of
``X1 Y1 Z1 ...`` labels, and one row per frame: ``Frame# Time x y z ...``. Missing values are read
from ``nan``/``NaN`` cells (what OpenSim and Pose2Sim write) or empty cells (older tools); they are
written as ``nan``, like OpenSim's own ``TRCFileAdapter``: OpenSim 4's table reader refuses a row
that ends in empty cells.

Axis conventions. The library's world frame is **Z up**. OpenSim, Pose2Sim and OpenCap write **Y
up**; Pose2Sim's files satisfy ``TRC (x, y, z) = world (y, z, x)``. The map between them is the
cyclic permutation ``world_from_yup`` / :func:`yup_from_world` (a proper rotation, so
handedness is kept; :func:`humar_jax.conventions.world_from_file` is the general map for any up axis). :func:`read_trc_world` returns world-frame metres whatever the file's axis
convention and units; the up axis is detected from the marker names when not given.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humar_jax.conventions import LENGTH_UNITS_M, world_from_file, yup_from_world
from humar_jax.errors import InputFileError
from humar_jax.safe_io import check_input_file, write_text
from humar_jax.validate import check_rate_hz


# Marker-name fragments used to detect the up axis (upper-body vs foot markers).
_TOP_HINTS = ("head", "nose", "neck", "c7", "shoulder", "eye", "ear")
_BOTTOM_HINTS = ("ankle", "heel", "toe", "calc", "meta", "foot")
#: A coordinate beyond this (metres, after the file's units) is a corrupt cell, not a position.
MAX_ABS_M = 1e4
#: Plausible ``DataRate`` range, Hz (wider than the options' default: files from high-speed systems).
RATE_RANGE_HZ = (1e-3, 1e5)


@dataclass(frozen=True)
class Trc:
    """Contents of a TRC file, in the file's own axes and units.

    Attributes:
        names: marker names, ``(M,)``.
        xyz: positions ``(frames, M, 3)`` in ``units``, NaN where missing.
        rate_hz: ``DataRate``.
        units: ``"m"``, ``"mm"`` or ``"cm"``.
        frame_numbers: ``(frames,)`` integer ``Frame#`` column.
        time_s: ``(frames,)`` ``Time`` column.
    """

    names: tuple[str, ...]
    xyz: np.ndarray
    rate_hz: float
    units: str
    frame_numbers: np.ndarray
    time_s: np.ndarray

    @property
    def num_frames(self) -> int:
        return int(self.xyz.shape[0])

    def marker(self, name: str) -> np.ndarray:
        """``(frames, 3)`` trajectory of one marker."""
        try:
            return self.xyz[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"marker {name!r} not in TRC; it has {', '.join(self.names)}") from None


def _parse_float(cell: str) -> float:
    cell = cell.strip()
    if not cell:
        return math.nan
    return float(cell)


def read_trc(path: str | Path) -> Trc:
    """Read a TRC file. Raises :class:`InputFileError` on a missing, empty, malformed or truncated file."""
    path = Path(path)
    check_input_file(path, "TRC file")
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise InputFileError(f"cannot read TRC file {path}: {exc.strerror or exc}") from None
    lines = text.splitlines()
    if len(lines) < 5:
        raise InputFileError(f"{path} is not a TRC file: it has {len(lines)} lines, a TRC header has 5")
    if not lines[0].startswith("PathFileType"):
        raise InputFileError(f"{path} is not a TRC file: its first line does not start with 'PathFileType'")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    header = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    try:
        rate_hz = float(header["DataRate"])
        n_frames_header = int(float(header["NumFrames"]))
        n_markers = int(float(header["NumMarkers"]))
        units = header.get("Units", "m").lower() or "m"
    except (KeyError, ValueError) as exc:
        raise InputFileError(f"{path}: malformed TRC header line 3 ({exc!s})") from None
    if units not in LENGTH_UNITS_M:
        raise InputFileError(f"{path}: unknown TRC units {units!r} (expected m, mm or cm)")
    check_rate_hz(f"{path}: header DataRate", header["DataRate"], *RATE_RANGE_HZ, "fix line 3 of the file",
                  error=InputFileError)
    if n_markers < 1 or n_frames_header < 0:
        raise InputFileError(f"{path}: header NumMarkers {n_markers} / NumFrames {n_frames_header} must be positive")
    name_cells = lines[3].split("\t")[2:]
    names = tuple(c.strip() for c in name_cells if c.strip())
    if len(names) != n_markers:
        raise InputFileError(
            f"{path}: header says {n_markers} markers but the name line holds {len(names)}"
        )
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputFileError(f"{path}: marker name {twice[0]!r} appears more than once on line 4; names must be "
                             "unique (rename one of them)")
    rows = []
    width = 2 + 3 * n_markers
    last = max((i for i, line in enumerate(lines) if line.strip()), default=0)
    for lineno, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = line.split("\t")
        try:
            values = [_parse_float(c) for c in cells]
        except ValueError:
            raise InputFileError(f"{path}:{lineno}: non-numeric value in a data row") from None
        if lineno - 1 == last and not text.endswith(("\n", "\r")):
            # every writer ends a row with a new line: without one the last row (or its last number) was cut
            raise InputFileError(f"{path}:{lineno}: the last row holds {len(values)} of {width} values and the file "
                                 "does not end with a new line, so it is cut (an interrupted write?); export it again, "
                                 "or delete that row (or end it with a new line if it really is complete)")
        if len(values) < width:
            # OpenSim may drop trailing empty cells of missing markers: pad them as NaN.
            values += [math.nan] * (width - len(values))
        rows.append(values[:width])
    if not rows:
        raise InputFileError(f"{path}: the TRC holds no data rows")
    if len(rows) < n_frames_header:
        raise InputFileError(
            f"{path} is truncated: its header says {n_frames_header} frames but it holds {len(rows)}"
        )
    data = np.asarray(rows, dtype=float)
    _check_values(path, data, names, LENGTH_UNITS_M[units])
    return Trc(
        names=names,
        xyz=data[:, 2:].reshape(len(rows), n_markers, 3),
        rate_hz=rate_hz,
        units=units,
        frame_numbers=data[:, 0].astype(np.int64),
        time_s=data[:, 1],
    )


def _check_values(path: Path, data: np.ndarray, names: tuple[str, ...], scale_m: float) -> None:
    """Refuse non-finite times and coordinates beyond :data:`MAX_ABS_M` (a corrupt cell such as 1e30,
    which would otherwise pass into filters and shift the frames around it), naming row and column."""
    bad_t = ~np.isfinite(data[:, :2]).all(axis=1)
    if bad_t.any():
        r = int(np.argmax(bad_t))
        raise InputFileError(f"{path}: data row {r + 1} has a missing or non-finite Frame# / Time; every row "
                             "needs both")
    back = np.diff(data[:, 1]) <= 0
    if back.any():
        r = int(np.argmax(back)) + 1
        raise InputFileError(f"{path}: data row {r + 1} has Time {data[r, 1]:g} s, not after row {r}'s "
                             f"{data[r - 1, 1]:g} s; the rows must be in increasing time (frames mixed or repeated?)")
    with np.errstate(invalid="ignore"):
        bad = np.abs(data[:, 2:]) * scale_m > MAX_ABS_M
    bad |= np.isinf(data[:, 2:])
    if bad.any():
        r, c = (int(i) for i in np.argwhere(bad)[0])
        raise InputFileError(
            f"{path}: data row {r + 1} (frame {data[r, 0]:g}), marker {names[c // 3]} {'XYZ'[c % 3]} = "
            f"{data[r, 2 + c]:g}: beyond {MAX_ABS_M:g} m, so the file is corrupt there; fix or blank (nan) "
            "that cell")


def _head_minus_feet(names, xyz: np.ndarray) -> np.ndarray | None:
    """Mean head-ish minus mean foot-ish marker position ``(3,)`` (NaN where either is missing in
    every frame), or ``None`` when the names hold no head or no foot marker."""
    low = [n.lower() for n in names]
    top = [i for i, n in enumerate(low) if any(h in n for h in _TOP_HINTS)]
    bottom = [i for i, n in enumerate(low) if any(h in n for h in _BOTTOM_HINTS)]
    if not top or not bottom:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(xyz[:, top], axis=(0, 1)) - np.nanmean(xyz[:, bottom], axis=(0, 1))


def detect_up_axis(names: tuple[str, ...] | list[str], xyz: np.ndarray) -> str | None:
    """Guess the up axis (``"x"``, ``"y"`` or ``"z"``) from head-ish vs foot-ish markers.

    Returns ``None`` when the names give no hint (then the caller must be told the convention);
    :func:`_undetected_reason` says why.
    """
    diff = _head_minus_feet(names, xyz)
    if diff is None or not np.all(np.isfinite(diff)):
        return None
    axis = int(np.argmax(np.abs(diff)))
    if diff[axis] <= 0:
        return None  # upside-down data: refuse to guess
    return "xyz"[axis]


def _undetected_reason(path, names, xyz_m: np.ndarray) -> str:
    """Why :func:`detect_up_axis` gave no answer, in words a user can act on."""
    if not np.isfinite(xyz_m).any():
        return f"{path}: every coordinate of the TRC is missing (nan); there are no positions to use"
    diff = _head_minus_feet(names, xyz_m)
    if diff is None:
        return (f"{path}: cannot tell whether the TRC is Y-up or Z-up: no head and foot markers among its names; "
                "pass the convention explicitly (--up y or --up z)")
    if not np.all(np.isfinite(diff)):
        return (f"{path}: the head or the foot markers are missing (nan) in every frame, so the up axis cannot "
                "be detected; pass --up y or --up z, or check the export")
    i = int(np.argmax(np.abs(diff)))
    axis = "XYZ"[i]
    return (f"{path}: the head markers are below the feet along {axis} ({diff[i]:+.2f} m):"
            f" the TRC is upside down (a {axis} axis flipped on export?); fix the export, or pass --up y or --up z "
            "if it really is so")


def read_trc_world(path: str | Path, up: str | None = None, verify_up: bool = False) -> tuple[Trc, np.ndarray, str]:
    """Read a TRC and return ``(trc, p_world_m, up)`` with ``p_world_m`` ``(frames, M, 3)`` Z-up metres.

    Args:
        up: the file's up axis, ``"y"`` (OpenSim/Pose2Sim/OpenCap) or ``"z"``; detected when ``None``.
        verify_up: refuse an ``up`` that contradicts the head and foot markers (e.g. ``--up y`` on a
            Z-up file, which would be fitted as a person lying down).
    """
    trc = read_trc(path)
    xyz_m = trc.xyz * LENGTH_UNITS_M[trc.units]
    if up is None:
        up = detect_up_axis(trc.names, xyz_m)
        if up is None:
            raise InputFileError(_undetected_reason(path, trc.names, xyz_m))
    elif verify_up:
        guess = detect_up_axis(trc.names, xyz_m)
        if guess in ("y", "z") and guess != up.lower():
            raise InputFileError(
                f"{path}: --up {up} given, but the head markers are above the feet along {guess.upper()}, so the "
                f"file is {guess.upper()}-up; the result would be wrong. Pass --up {guess} or leave --up out "
                "to use the detected axis.")
    up = up.lower()
    if up not in ("y", "z"):
        raise InputFileError(f"{path}: unsupported up axis {up!r}; only Y-up and Z-up TRCs are read")
    return trc, world_from_file(xyz_m, up), up


def write_trc(
    path: str | Path,
    names: list[str] | tuple[str, ...],
    p_world_m: np.ndarray,
    rate_hz: float,
    up: str = "y",
    units: str = "m",
    start_frame: int = 1,
    file_name: str | None = None,
) -> Path:
    """Write world-frame marker positions ``(frames, M, 3)`` (Z-up, metres) to a TRC.

    Args:
        up: axis convention of the file: ``"y"`` (default; OpenSim and Pose2Sim) or ``"z"``.
        units: ``"m"``, ``"mm"`` or ``"cm"``.
        start_frame: number of the first frame in the ``Frame#`` column; the ``Time`` column is
            ``frame / rate_hz``, as Pose2Sim writes it (frame 1 at ``1/rate``).
        file_name: the name in the header line (default ``path``'s; give it when ``path`` is a temporary).
    NaN values are written as ``nan``, which OpenSim (``TimeSeriesTableVec3``, ``MarkerData``, the IK
    tool) reads as a missing marker; empty cells would not do: OpenSim 4 rejects a row that ends in
    empty cells (a missing last marker).
    """
    path = Path(path)
    p = np.asarray(p_world_m, dtype=float)
    if p.ndim != 3 or p.shape[-1] != 3 or p.shape[1] != len(names):
        raise ValueError(f"p_world_m must be (frames, {len(names)}, 3), got {p.shape}")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    if up not in ("y", "z") or units not in LENGTH_UNITS_M:
        raise ValueError(f"up must be 'y' or 'z' and units one of {', '.join(LENGTH_UNITS_M)}; got {up!r}, {units!r}")
    xyz = yup_from_world(p) if up == "y" else p
    xyz = xyz / LENGTH_UNITS_M[units]
    n_frames, n_markers = p.shape[:2]
    out = [
        f"PathFileType\t4\t(X/Y/Z)\t{file_name or path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate_hz:g}\t{rate_hz:g}\t{n_frames}\t{n_markers}\t{units}\t{rate_hz:g}\t{start_frame}\t{n_frames}",
        "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t",
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n_markers + 1)),
    ]
    for f in range(n_frames):
        cells = [str(start_frame + f), repr(float((start_frame + f) / rate_hz))]
        cells += ["nan" if not np.isfinite(v) else repr(float(v)) for v in xyz[f].ravel()]
        out.append("\t".join(cells))
    return write_text(path, "\n".join(out) + "\n")
