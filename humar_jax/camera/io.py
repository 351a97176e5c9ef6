"""Calibration files -> :class:`~humar_jax.camera.model.CameraRig`, and back.

Formats read by :func:`read_calibration` (chosen by the file name):

* Pose2Sim TOML (``.toml``): one table per camera with ``size = [w, h]``, ``matrix`` (3x3),
  ``distortions`` (k1, k2, p1, p2[, k3]), ``rotation`` (Rodrigues, world->camera), ``translation``
  (world->camera, metres), ``fisheye = false``; of a ``[metadata]`` table only ``world_up``,
  ``floor_known`` and ``world_origin`` are read (written by humar-jax, see below).
* Qualisys ``.qca.txt`` (XML): converted exactly as Pose2Sim's ``calib_qca_fun`` does (see
  :func:`read_qca`), so it gives the cameras of the ``.toml`` Pose2Sim writes from it.
* OpenCV FileStorage (``.yml``, ``.yaml``, ``.xml``): a stereo pair ``K1 D1 K2 D2 R T`` as
  ``cv2.stereoCalibrate`` returns it (camera 1 is the world), or per-camera nodes
  ``names``, ``K_<name>``, ``dist_<name>``, ``Rot_<name>`` (3x3) or ``R_<name>`` (Rodrigues or 3x3),
  ``T_<name>``, optional ``size_<name>`` = ``[w, h]`` (EasyMocap / :func:`write_calibration_opencv`),
  or one camera's ``camera_matrix``, ``distortion_coefficients``, ``image_width``, ``image_height``
  (OpenCV's calibration sample; identity extrinsics unless ``rvec``/``tvec`` are present); read
  by :mod:`humar_jax.camera.opencv_io`.
* CMU Panoptic JSON (``calibration_*.json``): ``K``, ``distCoef`` (5), ``R``, ``t`` in centimetres;
  HD cameras by default; converted to metres.

Units: lengths must be metres. ``units=None`` refuses a calibration whose cameras are more than
:data:`MAX_CAMERA_DISTANCE_M` from the world origin (almost surely millimetres) and says to pass
``--units mm``; ``units="mm"`` / ``"cm"`` convert, ``units="m"`` accepts the file as metres without
the check. Every rig is checked by :func:`~humar_jax.camera.model.validate_rig` (a non-rotation is refused).

World frame (:mod:`humar_jax.camera.world`): every rig returned by :func:`read_calibration` is in the
project's world, Z up, metres. Qualisys, Pose2Sim TOML and per-camera OpenCV files are Z-up with the
floor at ``z = 0`` (checked: most cameras must look within 60 deg of the horizontal, none may be
more than 0.1 m below the floor); Panoptic (y down) is rotated by ``R_world_from_up("-y")``; a stereo pair's world is
camera 1's frame and is refused unless ``world=WorldOptions(from_camera=1, floor_m=H)`` or
``WorldOptions(up="-y")`` says how to make it Z-up; so is any file with a camera at the origin with
identity rotation. ``world_up`` / ``floor_known`` metadata (TOML ``[metadata]``, OpenCV nodes) override
the format's default; :meth:`WorldFrame.metadata` writes them.
"""

from __future__ import annotations

import json
import re
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from humar_jax.camera.model import CameraRig, make_rig, validate_rig
from humar_jax.camera.opencv_io import dist5, read_opencv, write_calibration_opencv
from humar_jax.camera.world import (FileWorld, WorldFrame, WorldOptions, file_world_from_metadata,
                                    to_project_world, with_camera_frame_check)
from humar_jax.errors import CalibrationError, InputFileError
from humar_jax.safe_io import check_input_file, write_text

__all__ = ["read_calibration", "read_calibration_world", "read_calibration_file", "read_qca",
           "write_calibration_toml", "write_calibration_opencv", "WorldOptions", "WorldFrame", "FileWorld"]

#: A camera farther than this from the world origin means the file is not in metres.
MAX_CAMERA_DISTANCE_M = 50.0
#: Where cameras usually stand (m from the origin): picks the likelier unit of a non-metre file.
TYPICAL_CAMERA_DISTANCE_M = 3.0
UNIT_SCALE_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def read_calibration(path, units: str | None = None, cameras: list[str] | None = None,
                     world: WorldOptions | None = None) -> CameraRig:
    """Read a calibration file (format from its name, see the module docstring) as a checked rig in
    the project's world (Z up, metres); :func:`read_calibration_world` also returns how.

    Args:
        path: ``.toml``, ``.qca.txt``, ``.yml``/``.yaml``/``.xml`` or Panoptic ``.json``.
        units: length unit of the file's translations: ``None`` (metres, refusing millimetres),
            ``"m"``, ``"cm"`` or ``"mm"``. Qualisys (mm) and Panoptic (cm) files have known units
            and ignore ``None``.
        cameras: names of the cameras to keep, in that order (default: all; Panoptic: all HD).
        world: what to do with the file's world (:class:`~humar_jax.camera.world.WorldOptions`;
            default: what the format says, refusing a camera-frame world such as a stereo YAML's).
    Raises:
        InputFileError: missing, empty, truncated or malformed file (named in the message).
        CalibrationError: unsupported model, wrong units, not a rotation, unknown camera name, a
            world that is not (or does not look) Z-up without an option saying how to make it so.
        ConfigError: inconsistent ``world`` options.
    """
    return read_calibration_world(path, units, cameras, world)[0]


def read_calibration_world(path, units: str | None = None, cameras: list[str] | None = None,
                           world: WorldOptions | None = None) -> tuple[CameraRig, WorldFrame]:
    """:func:`read_calibration` and the :class:`~humar_jax.camera.world.WorldFrame` it put the rig in."""
    rig, file_world = _read_file(path, units, cameras)
    rig, frame = to_project_world(rig, file_world, world, source=str(path))
    if cameras is not None:
        rig = _select(rig, cameras, Path(path))
    return validate_rig(rig, source=str(path)), frame


def read_calibration_file(path, units: str | None = None, cameras: list[str] | None = None
                          ) -> tuple[CameraRig, FileWorld]:
    """The rig in the *file's* frame (metres) and what the file says about that frame, without
    converting or refusing it: for tools that only use the intrinsics or keep the extrinsics as they
    are (``humar calibrate extrinsics``, ``--update``, ``show``)."""
    rig, file_world = _read_file(path, units, cameras)
    if cameras is not None:
        rig = _select(rig, cameras, Path(path))
    return validate_rig(rig, source=str(path)), file_world


def _read_file(path, units, cameras) -> tuple[CameraRig, FileWorld]:
    path = Path(path)
    if units is not None and units not in UNIT_SCALE_TO_M:
        raise CalibrationError(f"unknown length unit {units!r}: use one of {sorted(UNIT_SCALE_TO_M)}")
    check_input_file(path, "calibration file")
    if path.stat().st_size == 0:
        raise InputFileError(f"calibration file is empty: {path}")
    name = path.name.lower()
    meta = {}
    if name.endswith(".qca.txt"):
        rig, known = read_qca(path), "m"
        default = FileWorld("+z", True, "Qualisys' global frame (the L-frame on the floor)")
    elif name.endswith(".toml"):
        (rig, meta), known = _read_pose2sim_toml(path), None
        default = FileWorld("+z", True, "Pose2Sim's world (the calibration object, on the floor)")
    elif name.endswith((".yml", ".yaml", ".xml")):
        rig, layout, meta = read_opencv(path)
        known = None
        if layout == "stereo":
            default = FileWorld(None, False, "camera cam_01's optical centre", camera_frame=0)
        else:
            default = FileWorld("+z", True, "the file's world (assumed Z-up, floor at z = 0)")
    elif name.endswith(".json"):
        rig, known = _read_panoptic_json(path, select_hd=cameras is None), "cm"
        default = FileWorld("-y", True, "the Panoptic dome's origin (on its floor)")
    else:
        raise InputFileError(f"{path}: unknown calibration format; expected .toml (Pose2Sim), .qca.txt "
                             "(Qualisys), .yml/.yaml/.xml (OpenCV) or .json (CMU Panoptic)")
    if known == "cm":  # Panoptic is always centimetres; an explicit unit overrides
        rig = _scale(rig, UNIT_SCALE_TO_M[units or "cm"])
    elif known is None:
        if units is None:
            _refuse_millimetres(rig, path)
        else:
            rig = _scale(rig, UNIT_SCALE_TO_M[units])
    rig = validate_rig(rig, source=str(path))
    file_world = file_world_from_metadata(meta, default, str(path))
    if "world_up" not in meta:
        file_world = with_camera_frame_check(rig, file_world)
    return rig, file_world


# --------------------------------------------------------------------------------------------------
# Pose2Sim TOML
# --------------------------------------------------------------------------------------------------

def _read_pose2sim_toml(path: Path) -> tuple[CameraRig, dict]:
    import cv2

    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: not a valid TOML file ({exc}); is it truncated?") from None
    tables = {k: v for k, v in data.items() if k != "metadata" and isinstance(v, dict)}
    if not tables:
        raise InputFileError(f"{path}: no camera tables (expected [cam_01] ... with size, matrix, "
                             "distortions, rotation, translation)")
    names, K, D, R, T, S = [], [], [], [], [], []
    for key, cam in tables.items():
        where = f"{path}, camera [{key}]"
        missing = [f for f in ("size", "matrix", "distortions", "rotation", "translation") if f not in cam]
        if missing:
            raise InputFileError(f"{where}: missing {', '.join(missing)}")
        if cam.get("fisheye", False):
            raise CalibrationError(f"{where}: fisheye = true; only the OpenCV pinhole model with "
                                   "(k1, k2, p1, p2, k3) distortion is supported. Recalibrate with the "
                                   "standard model or undistort the images first.")
        size = _array(cam["size"], (2,), where, "size")
        K.append(_array(cam["matrix"], (3, 3), where, "matrix"))
        d = np.asarray(cam["distortions"], dtype=float).reshape(-1) if _numeric(cam["distortions"]) else None
        if d is None or d.size not in (4, 5):
            raise InputFileError(f"{where}: distortions must be 4 or 5 numbers (k1, k2, p1, p2[, k3])")
        D.append(d if d.size == 5 else np.append(d, 0.0))
        rot = np.asarray(cam["rotation"], dtype=float) if _numeric(cam["rotation"]) else np.zeros(0)
        if rot.shape == (3,):
            R.append(cv2.Rodrigues(rot)[0])
        elif rot.shape == (3, 3):
            R.append(rot)
        else:
            raise InputFileError(f"{where}: rotation must be a Rodrigues vector (3 numbers) or a 3x3 matrix")
        T.append(_array(cam["translation"], (3,), where, "translation"))
        S.append(tuple(size))
        names.append(str(cam.get("name", key)))
    meta = data.get("metadata", {})
    return make_rig(np.stack(K), np.stack(D), np.stack(R), np.stack(T), names, S), meta if isinstance(meta, dict) else {}


def write_calibration_toml(path, rig: CameraRig, metadata: dict | None = None) -> Path:
    """Write ``rig`` as a Pose2Sim calibration TOML (Rodrigues rotations, metres); returns the path.

    The file is written next to the target and renamed, so a failure never leaves half a file.
    """
    import cv2

    path = Path(path)
    validate_rig(rig)
    K, D = np.asarray(rig.K, np.float64), np.asarray(rig.dist, np.float64)
    R, T = np.asarray(rig.R_cam_world, np.float64), np.asarray(rig.t_cam_world_m, np.float64)
    names = rig.names or tuple(f"cam_{i + 1:02d}" for i in range(rig.num_views))
    sizes = rig.size_wh or tuple((int(round(2 * k[0, 2] + 1)), int(round(2 * k[1, 2] + 1))) for k in K)
    lines = []
    for i, name in enumerate(names):
        rvec = cv2.Rodrigues(R[i])[0].reshape(3)
        lines += [f"[{_toml_key(name)}]", f'name = "{name}"', f"size = {_fmt(np.asarray(sizes[i], float))}",
                  f"matrix = {_fmt(K[i])}", f"distortions = {_fmt(D[i])}", f"rotation = {_fmt(rvec)}",
                  f"translation = {_fmt(T[i])}", "fisheye = false", ""]
    meta = {"adjusted": False, "error": 0.0, **(metadata or {})}
    lines.append("[metadata]")
    for k, v in meta.items():
        value = str(v).lower() if isinstance(v, bool) else (repr(float(v)) if isinstance(v, (int, float))
                                                              else json.dumps(str(v)))
        lines.append(f"{_toml_key(k)} = {value}")
    write_text(path, "\n".join(lines) + "\n")
    return path


# --------------------------------------------------------------------------------------------------
# Qualisys
# --------------------------------------------------------------------------------------------------

def read_qca(path, binning_factor: int = 1, pose2sim_distortion: bool = True) -> CameraRig:
    """Read a Qualisys ``.qca.txt`` calibration as Pose2Sim's ``calib_qca_fun`` converts it.

    Qualisys stores, per camera, the camera->world pose (``transform``: rotation ``r11..r33`` and the
    camera position ``x, y, z`` in mm) and intrinsics in sensor sub-pixel units (64 per pixel).
    Pose2Sim's conversion, reproduced here: ``fx = focalLengthU / 64 / binning``, ``cx =
    centerPointU / 64 / binning - fov_video.left`` (same for v), size from ``fov_video``;
    distortion coefficients are also divided by 64 and by the binning factor, as Pose2Sim does, so
    that the rig equals Pose2Sim's TOML; ``pose2sim_distortion=False`` keeps Qualisys' raw
    coefficients instead (a checkerboard calibration of the demo cameras finds k1, k2 of the
    order of the raw values, k1 ~ -0.05, k2 ~ 0.15: see docs/cameras.md); ``R_cam_world = Rx(pi) @ M`` with ``M`` the ``r11..r33`` matrix read row by row
    and ``t = -R_cam_world @ position_m`` (Qualisys cameras look along -z with y up; OpenCV's look
    along +z with y down, hence the half-turn about x). Only cameras of model "video" or "none" are
    kept, ordered by natural sort of their serial. A camera with a non-zero ``viewrotation`` is
    refused (:class:`CalibrationError`).
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputFileError(f"{path}: not a valid Qualisys .qca.txt XML file ({exc}); is it truncated?") from None
    cams = root.findall("cameras/camera")
    if not cams:
        raise InputFileError(f"{path}: no <cameras><camera> elements; is this a Qualisys calibration?")
    half_turn_x = np.diag([1.0, -1.0, -1.0])
    rows = []
    for cam in cams:
        serial = cam.get("serial", "")
        if not any(m in cam.get("model", "").lower() for m in ("video", "none")):
            continue  # marker-only cameras
        where = f"{path}, camera {serial!r}"
        if cam.get("viewrotation", "0") not in ("0", "0.0", ""):
            raise CalibrationError(
                f"{where}: viewrotation = {cam.get('viewrotation')}: the image of this camera is rotated "
                "in QTM, and neither Pose2Sim nor humar-jax converts rotated views. Export the "
                "calibration with the camera's native orientation (viewrotation 0).")
        try:
            fov, intr, tr = cam.find("fov_video"), cam.find("intrinsic"), cam.find("transform")
            left, top = float(fov.get("left")), float(fov.get("top"))
            w = (float(fov.get("right")) - left + 1) / binning_factor
            h = (float(fov.get("bottom")) - top + 1) / binning_factor
            g = lambda key: float(intr.get(key)) / 64 / binning_factor  # noqa: E731
            gd = g if pose2sim_distortion else (lambda key: float(intr.get(key)))  # noqa: E731
            K = np.array([[g("focalLengthU"), 0.0, g("centerPointU") - left],
                          [0.0, g("focalLengthV"), g("centerPointV") - top], [0.0, 0.0, 1.0]])
            D = np.array([gd("radialDistortion1"), gd("radialDistortion2"), gd("tangentalDistortion1"),
                          gd("tangentalDistortion2"),
                          0.0 if pose2sim_distortion else float(intr.get("radialDistortion3", 0.0))])
            M = np.array([[float(tr.get(f"r{i}{j}")) for j in (1, 2, 3)] for i in (1, 2, 3)])
            pos_m = np.array([float(tr.get(a)) for a in "xyz"]) / 1000.0
        except (AttributeError, TypeError, ValueError) as exc:
            raise InputFileError(f"{where}: missing or malformed fov_video / intrinsic / transform ({exc})") from None
        R = half_turn_x @ M
        rows.append((serial, K, D, R, -R @ pos_m, (w, h)))
    if not rows:
        raise InputFileError(f"{path}: no video camera (model 'video' or 'none') in the file")
    rows.sort(key=lambda r: _natural_key(r[0]))
    names, K, D, R, T, S = zip(*rows)
    return make_rig(np.stack(K), np.stack(D), np.stack(R), np.stack(T), names, S)


# --------------------------------------------------------------------------------------------------
# CMU Panoptic
# --------------------------------------------------------------------------------------------------

def _read_panoptic_json(path: Path, select_hd: bool) -> CameraRig:
    """Panoptic calibration in its native centimetres (scaled to metres by the caller)."""
    try:
        data = json.loads(path.read_text())
        cams = data["cameras"]
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: not valid JSON ({exc}); is it truncated?") from None
    except (KeyError, TypeError):
        raise InputFileError(f"{path}: no 'cameras' list; is this a CMU Panoptic calibration_*.json?") from None
    if select_hd:
        cams = [c for c in cams if c.get("type") == "hd"]
    if not cams:
        raise InputFileError(f"{path}: no {'HD ' if select_hd else ''}cameras in the file")
    names, K, D, R, T, S = [], [], [], [], [], []
    for c in cams:
        try:
            names.append(str(c["name"]))
            K.append(np.asarray(c["K"], dtype=float).reshape(3, 3))
            D.append(dist5(np.asarray(c["distCoef"], dtype=float), path, f"{c['name']}.distCoef"))
            R.append(np.asarray(c["R"], dtype=float).reshape(3, 3))
            T.append(np.asarray(c["t"], dtype=float).reshape(3))
            S.append(tuple(np.asarray(c["resolution"], dtype=float).reshape(2)))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputFileError(f"{path}: camera {c.get('name', '?')!r}: missing or malformed "
                                 f"K / distCoef / R / t / resolution ({exc})") from None
    return make_rig(np.stack(K), np.stack(D), np.stack(R), np.stack(T), names, S)


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------

def _refuse_millimetres(rig: CameraRig, path: Path) -> None:
    dist_m = np.linalg.norm(np.asarray(rig.camera_centres_world_m(), np.float64), axis=-1)
    far = float(np.nanmax(dist_m)) if dist_m.size else 0.0
    if far > MAX_CAMERA_DISTANCE_M:
        # the unit that puts the cameras (median distance) nearest a room-scale TYPICAL_CAMERA_DISTANCE_M
        typical = float(np.nanmedian(dist_m))
        unit = min(("cm", "mm"), key=lambda u: abs(np.log(typical * UNIT_SCALE_TO_M[u] / TYPICAL_CAMERA_DISTANCE_M)))
        other = "mm" if unit == "cm" else "cm"
        raise CalibrationError(
            f"{path}: a camera is {far:.0f} length units from the world origin; lengths must be metres "
            f"and no camera is expected beyond {MAX_CAMERA_DISTANCE_M:.0f} m, so this calibration is "
            f"most likely in {'centimetres' if unit == 'cm' else 'millimetres'} (cameras about "
            f"{typical * UNIT_SCALE_TO_M[unit]:.1f} m away). Pass `--units {unit}` (read_calibration(..., "
            f"units='{unit}')) to convert it, `--units {other}` if it is in {other}, or `--units m` if it "
            "really is in metres.")


def _scale(rig: CameraRig, factor: float) -> CameraRig:
    if factor == 1.0:
        return rig
    import dataclasses

    return dataclasses.replace(rig, t_cam_world_m=rig.t_cam_world_m * factor)


def _select(rig: CameraRig, cameras, path: Path) -> CameraRig:
    index = {n: i for i, n in enumerate(rig.names)}
    unknown = [c for c in cameras if c not in index]
    if unknown:
        raise CalibrationError(f"{path}: no camera named {', '.join(map(repr, unknown))}; "
                               f"available: {', '.join(rig.names)}")
    return rig.select([index[c] for c in cameras])


def _numeric(value) -> bool:
    try:
        return np.asarray(value, dtype=float).size > 0
    except (TypeError, ValueError):
        return False


def _array(value, shape, where, key) -> np.ndarray:
    if not _numeric(value) or np.asarray(value, dtype=float).shape != shape:
        raise InputFileError(f"{where}: {key} must be numbers of shape {shape}, got {value!r}")
    return np.asarray(value, dtype=float)


def _natural_key(s: str):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]


def _fmt(a) -> str:
    """A number or nested array as a TOML value (full float64 precision)."""
    return "[ " + ", ".join(_fmt(x) for x in a) + "]" if np.ndim(a) else repr(float(a))


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)

