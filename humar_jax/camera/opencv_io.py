"""OpenCV FileStorage calibrations (``.yml``, ``.yaml``, ``.xml``), read and written.

Layouts read: a stereo pair ``K1 D1 K2 D2 R T`` as ``cv2.stereoCalibrate`` returns it (camera 1's
frame is the world), per-camera nodes ``names``, ``K_<n>``, ``dist_<n>``, ``Rot_<n>`` / ``R_<n>``,
``T_<n>``, optional ``size_<n>`` (EasyMocap, :func:`write_calibration_opencv`), or OpenCV's
calibration sample (``camera_matrix``, ``distortion_coefficients``, ``image_width``,
``image_height``; identity extrinsics unless ``rvec``/``tvec``). Optional ``world_up`` (string) and
``floor_known`` (0/1) nodes state the world frame (see :mod:`humar_jax.camera.world`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humar_jax.camera.model import CameraRig, make_rig, validate_rig
from humar_jax.errors import CalibrationError, InputFileError
from humar_jax.safe_io import staged


def read_opencv(path: Path) -> tuple[CameraRig, str, dict]:
    """``(rig in the file's frame and units, layout "stereo" | "names" | "single", world metadata)``;
    the metadata holds ``world_up`` / ``floor_known`` / ``world_origin`` where the file has them."""
    import cv2

    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser raises either on a truncated file
        raise InputFileError(f"{path}: not a valid OpenCV FileStorage file ({str(exc).strip()}); "
                             "is it truncated?") from None
    if not fs.isOpened():
        raise InputFileError(f"{path}: OpenCV cannot open it as a FileStorage YAML/XML file")
    try:
        def mat(key, required=True):
            node = fs.getNode(key)
            if node.empty() or node.isNone():
                if required:
                    raise InputFileError(f"{path}: missing node {key!r}")
                return None
            if node.isInt() or node.isReal():
                return np.array([node.real()])
            if node.isSeq():  # a plain sequence rather than an !!opencv-matrix
                items = [node.at(i) for i in range(node.size())]
                if not all(it.isInt() or it.isReal() for it in items):
                    raise InputFileError(f"{path}: node {key!r} is not a sequence of numbers")
                return np.array([it.real() for it in items])
            m = node.mat() if node.isMap() else None
            if m is None:
                raise InputFileError(f"{path}: node {key!r} is not a matrix of numbers")
            return np.asarray(m, dtype=np.float64)

        def size(suffix=""):
            for k in (f"size{suffix}", f"image_size{suffix}", f"imageSize{suffix}"):
                m = mat(k, required=False)
                if m is not None and m.size == 2:
                    return tuple(m.reshape(2))
            w, h = mat(f"W{suffix}", False), mat(f"H{suffix}", False)
            if w is None and not suffix:
                w, h = mat("image_width", False), mat("image_height", False)
            if w is not None and h is not None:
                return float(w.reshape(-1)[0]), float(h.reshape(-1)[0])
            return None

        def rotation(m, key):
            if m.size == 3:
                return cv2.Rodrigues(m.reshape(3))[0]
            if m.size == 9:
                return m.reshape(3, 3)
            raise InputFileError(f"{path}: node {key!r} must be a Rodrigues vector (3) or a 3x3 matrix")

        if not fs.getNode("K1").empty():  # stereo pair: camera 1 defines the world
            layout = "stereo"
            K = [mat("K1"), mat("K2")]
            D = [dist5(mat("D1"), path, "D1"), dist5(mat("D2"), path, "D2")]
            R = [np.eye(3), rotation(mat("R"), "R")]
            T = [np.zeros(3), mat("T").reshape(3)]
            names, S = ["cam_01", "cam_02"], [size("1") or size(), size("2") or size()]
        elif not fs.getNode("names").empty():
            layout = "names"
            node = fs.getNode("names")
            names = [node.at(i).string() for i in range(node.size())]
            K, D, R, T, S = [], [], [], [], []
            for n in names:
                K.append(mat(f"K_{n}"))
                d = mat(f"dist_{n}", False)
                D.append(dist5(d if d is not None else mat(f"D_{n}"), path, f"dist_{n}"))
                rot = mat(f"Rot_{n}", False)
                R.append(rot.reshape(3, 3) if rot is not None else rotation(mat(f"R_{n}"), f"R_{n}"))
                T.append(mat(f"T_{n}").reshape(3))
                S.append(size(f"_{n}"))
        elif not fs.getNode("camera_matrix").empty():
            layout = "single"
            names = ["cam_01"]
            K = [mat("camera_matrix")]
            D = [dist5(mat("distortion_coefficients"), path, "distortion_coefficients")]
            rv, tv = mat("rvec", False), mat("tvec", False)
            R = [rotation(rv, "rvec") if rv is not None else np.eye(3)]
            T = [tv.reshape(3) if tv is not None else np.zeros(3)]
            S = [size()]
        else:
            raise InputFileError(f"{path}: no known layout: expected a stereo pair (K1, D1, K2, D2, R, T), "
                                 "per-camera nodes (names, K_<name>, dist_<name>, R_<name>/Rot_<name>, "
                                 "T_<name>) or camera_matrix + distortion_coefficients")
        meta = {}
        for key in ("world_up", "world_origin"):
            if fs.getNode(key).isString():
                meta[key] = fs.getNode(key).string()
        if fs.getNode("floor_known").isInt():
            meta["floor_known"] = bool(fs.getNode("floor_known").real())
    except (cv2.error, SystemError) as exc:
        raise InputFileError(f"{path}: malformed OpenCV FileStorage content ({str(exc).strip()})") from None
    finally:
        fs.release()
    for i, k in enumerate(K):
        if k.shape != (3, 3):
            raise InputFileError(f"{path}: camera {names[i]!r}: K must be 3x3, got {k.shape}")
    # image size unknown -> twice the principal point (as Pose2Sim does for EasyMocap files)
    S = [s if s is not None else (2 * k[0, 2] + 1, 2 * k[1, 2] + 1) for s, k in zip(S, K)]
    return make_rig(np.stack(K), np.stack(D), np.stack(R), np.stack(T), names, S), layout, meta


def write_calibration_opencv(path, rig: CameraRig, metadata: dict | None = None) -> Path:
    """Write ``rig`` as OpenCV FileStorage (YAML or XML by extension): ``names``, ``K_<n>``,
    ``dist_<n>`` (1x5), ``Rot_<n>`` (3x3), ``R_<n>`` (Rodrigues 3x1), ``T_<n>`` (3x1, metres),
    ``size_<n>`` (``[w, h]``), and ``metadata`` (e.g. :meth:`~humar_jax.camera.world.WorldFrame.metadata`)
    as string / integer nodes (a bool as 0/1)."""
    import cv2

    path = Path(path)
    validate_rig(rig)
    names = rig.names or tuple(f"cam_{i + 1:02d}" for i in range(rig.num_views))
    with staged(path) as (tmp,):
        _write(cv2, tmp, path, rig, names, metadata)
    return path


def _write(cv2, tmp: Path, path: Path, rig: CameraRig, names, metadata) -> None:
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise InputFileError(f"cannot write {path} (is its folder writable?)")
    for key, value in (metadata or {}).items():
        fs.write(key, int(value) if isinstance(value, bool) else value)
    fs.startWriteStruct("names", cv2.FILE_NODE_SEQ)
    for n in names:
        fs.write("", n)
    fs.endWriteStruct()
    for i, n in enumerate(names):
        R = np.asarray(rig.R_cam_world[i], np.float64)
        fs.write(f"K_{n}", np.asarray(rig.K[i], np.float64))
        fs.write(f"dist_{n}", np.asarray(rig.dist[i], np.float64).reshape(1, 5))
        fs.write(f"Rot_{n}", R)
        fs.write(f"R_{n}", cv2.Rodrigues(R)[0])
        fs.write(f"T_{n}", np.asarray(rig.t_cam_world_m[i], np.float64).reshape(3, 1))
        if rig.size_wh:
            fs.write(f"size_{n}", np.asarray(rig.size_wh[i], np.float64).reshape(1, 2))
    fs.release()


def dist5(d, path, key) -> np.ndarray:
    """``(5,)`` ``(k1, k2, p1, p2, k3)`` from 4 or more terms; rational / thin-prism terms refused."""
    d = np.asarray(d, dtype=float).reshape(-1)
    if d.size < 4:
        raise InputFileError(f"{path}: {key} must have at least 4 distortion terms, got {d.size}")
    if d.size > 5 and np.any(d[5:] != 0):
        raise CalibrationError(f"{path}: {key} has {d.size} distortion terms with non-zero rational / "
                               "thin-prism coefficients; only (k1, k2, p1, p2, k3) are supported. "
                               "Recalibrate without CALIB_RATIONAL_MODEL / CALIB_THIN_PRISM_MODEL.")
    return np.concatenate([d[:5], np.zeros(max(0, 5 - d.size))])
