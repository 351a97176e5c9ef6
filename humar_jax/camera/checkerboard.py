"""Checkerboard intrinsics (Zhang's method through OpenCV) and solvePnP extrinsics.

* :func:`find_board_corners`: ``cv2.findChessboardCorners`` (optionally on a downscaled copy for
  speed), refined by ``cv2.cornerSubPix`` at full resolution; falls back to
  ``cv2.findChessboardCornersSB`` (sector-based, more robust to blur and perspective).
* :func:`calibrate_intrinsics`: detection over many images (tqdm progress), images without a board
  are listed and skipped (fatal only when fewer than ``min_images`` remain), then
  ``cv2.calibrateCamera``; reports the RMS reprojection error overall and per image.
* :func:`solve_extrinsics`: world->camera pose from 3D-2D correspondences (``cv2.solvePnP``,
  iterative Levenberg-Marquardt from an SQPnP start), with its RMS reprojection error.
* :func:`extrinsics_from_board_image`: the same with the board defining the world frame.

Board geometry: ``corners_cols_rows`` are the numbers of *inner* corners, in OpenCV's
``patternSize`` order (points per row, points per column). Pose2Sim's ``intrinsics_corners_nb =
[4, 7]`` is passed to OpenCV as is, i.e. ``(4, 7)``: a board of 5 x 8 squares. Square sizes are
given in metres here (the CLI takes ``--square-mm``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humar_jax.errors import CalibrationError, ConfigError, InputFileError
from humar_jax.safe_io import check_input_file

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class Board:
    """A planar checkerboard: inner corners ``(points per row, points per column)`` and square size."""

    corners_cols_rows: tuple[int, int]
    square_m: float

    def __post_init__(self):
        c, r = self.corners_cols_rows
        if c < 2 or r < 2 or not self.square_m > 0:
            raise ConfigError(f"board needs >= 2x2 inner corners and a positive square size, got "
                              f"{self.corners_cols_rows} corners, {self.square_m} m squares")

    def object_points_m(self) -> np.ndarray:
        """``(N, 3)`` corner positions in the board frame (z = 0), metres, in OpenCV's corner order."""
        c, r = self.corners_cols_rows
        grid = np.mgrid[0:c, 0:r].T.reshape(-1, 2)
        return np.concatenate([grid * self.square_m, np.zeros((c * r, 1))], axis=1)


@dataclass(frozen=True)
class IntrinsicsConfig:
    """Options of :func:`calibrate_intrinsics`.

    Attributes:
        fix_k3: keep k3 = 0 (advised with few images; Pose2Sim writes 4 terms).
        fix_principal_point: keep the principal point at the image centre.
        fix_aspect_ratio: force fx = fy.
        detect_max_px: detect on a copy whose longest side is at most this (then refine at full
            resolution); 0 detects at full resolution.
        min_images: fewest images with a board for a calibration.
        progress: show a tqdm progress bar over images.
    """

    fix_k3: bool = True
    fix_principal_point: bool = False
    fix_aspect_ratio: bool = False
    detect_max_px: int = 0
    min_images: int = 3
    progress: bool = True


def default_config() -> IntrinsicsConfig:
    return IntrinsicsConfig()


@dataclass(frozen=True)
class IntrinsicsResult:
    """One camera's intrinsics from board images.

    ``K (3, 3)``, ``dist (5,)`` ``(k1, k2, p1, p2, k3)``, ``rms_px`` (OpenCV's overall RMS
    reprojection error), ``per_image_rms_px (n_used,)``, ``size_wh``, the images used and those
    where no board was found.
    """

    K: np.ndarray
    dist: np.ndarray
    rms_px: float
    per_image_rms_px: np.ndarray
    size_wh: tuple[int, int]
    used: tuple[str, ...]
    rejected: tuple[str, ...] = field(default=())


def list_images(folder) -> list[Path]:
    """Image files of ``folder`` (sorted), or ``[folder]`` when it is an image file."""
    folder = Path(folder)
    if folder.is_file():
        return [folder]
    if not folder.is_dir():
        raise InputFileError(f"image folder not found: {folder}")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
    if not files:
        raise InputFileError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) in {folder}")
    return files


def read_gray(path) -> np.ndarray:
    """``(H, W)`` uint8 grey image; :class:`InputFileError` when unreadable."""
    import cv2

    check_input_file(path, "image")
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InputFileError(f"cannot read image {path} (missing, truncated or not an image)")
    return img


def find_board_corners(gray: np.ndarray, board: Board, detect_max_px: int = 0) -> np.ndarray | None:
    """``(N, 2)`` sub-pixel inner corners of ``board`` in a grey image, or None when not found."""
    import cv2

    pattern = tuple(int(x) for x in board.corners_cols_rows)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    scale = 1.0
    if detect_max_px and max(gray.shape) > detect_max_px:
        scale = detect_max_px / max(gray.shape)
    attempts = [scale, 1.0] if scale < 1.0 else [1.0]
    corners = None
    for s in attempts:
        img = gray if s == 1.0 else cv2.resize(gray, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        found, c = cv2.findChessboardCorners(img, pattern, flags=flags)
        if found:
            # pixel-centre convention: x_full = (x_small + 0.5) / s - 0.5
            corners = ((c.reshape(-1, 2) + 0.5) / s - 0.5).astype(np.float32)
            # refinement window about half a square, at least 5 px, at most 11 px
            step = np.linalg.norm(np.diff(corners[:2], axis=0))
            half = int(np.clip(step / 4, 5, 11))
            criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
            corners = cv2.cornerSubPix(gray, corners.reshape(-1, 1, 2), (half, half), (-1, -1), criteria)
            return corners.reshape(-1, 2).astype(np.float64)
    found, c = cv2.findChessboardCornersSB(gray, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
                                           | cv2.CALIB_CB_ACCURACY)
    return c.reshape(-1, 2).astype(np.float64) if found else None


def calibrate_intrinsics(image_paths, board: Board, config: IntrinsicsConfig = IntrinsicsConfig(),
                         label: str = "") -> IntrinsicsResult:
    """Intrinsics of one camera from images of ``board`` (``cv2.calibrateCamera``).

    Raises :class:`InputFileError` when images differ in size or are unreadable, and
    :class:`CalibrationError` when fewer than ``config.min_images`` show the board.
    """
    import cv2
    from tqdm import tqdm

    paths = [Path(p) for p in image_paths]
    obj = board.object_points_m().astype(np.float32)
    used, rejected, img_pts, size = [], [], [], None
    for p in tqdm(paths, desc=f"corners {label}".strip(), unit="img", disable=not config.progress, leave=False):
        gray = read_gray(p)
        if size is None:
            size = gray.shape[::-1]
        elif gray.shape[::-1] != size:
            raise InputFileError(f"{p}: image size {gray.shape[1]}x{gray.shape[0]} differs from the first "
                                 f"image's {size[0]}x{size[1]}; one camera per folder")
        c = find_board_corners(gray, board, config.detect_max_px)
        if c is None:
            rejected.append(str(p))
        else:
            used.append(str(p))
            img_pts.append(c.astype(np.float32))
    if len(used) < config.min_images:
        raise CalibrationError(
            f"{label or 'camera'}: the {board.corners_cols_rows[0]}x{board.corners_cols_rows[1]} board was "
            f"found in only {len(used)} of {len(paths)} images (need {config.min_images}). Check "
            "--corners (inner corners, e.g. a board of 5x8 squares has 4x7) and add sharper images "
            "showing the whole board.")
    flags = 0
    if config.fix_k3:
        flags |= cv2.CALIB_FIX_K3
    if config.fix_principal_point:
        flags |= cv2.CALIB_FIX_PRINCIPAL_POINT
    if config.fix_aspect_ratio:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
    w, h = size
    f0 = 1.2 * max(w, h)  # an initial guess, needed when the principal point is fixed
    K0 = np.array([[f0, 0, (w - 1) / 2], [0, f0, (h - 1) / 2], [0, 0, 1]])
    if not (config.fix_principal_point or config.fix_aspect_ratio):
        K0 = None
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [obj] * len(img_pts), img_pts, size, K0, None,
        flags=flags | (cv2.CALIB_USE_INTRINSIC_GUESS if K0 is not None else 0), criteria=criteria)
    per_image = []
    for pts, rv, tv in zip(img_pts, rvecs, tvecs):
        proj, _ = cv2.projectPoints(obj.astype(np.float64), rv, tv, K, dist)
        per_image.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pts) ** 2, axis=1)))))
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist.reshape(-1)[:5]
    return IntrinsicsResult(K=np.asarray(K, np.float64), dist=d, rms_px=float(rms),
                            per_image_rms_px=np.asarray(per_image), size_wh=(int(w), int(h)),
                            used=tuple(used), rejected=tuple(rejected))


def solve_extrinsics(p_world_m: np.ndarray, uv_px: np.ndarray, K: np.ndarray, dist: np.ndarray):
    """World->camera pose from ``N >= 4`` correspondences ``p_world_m (N, 3)``, ``uv_px (N, 2)``.

    Rows with NaN are ignored. Returns ``(R_cam_world (3, 3), t_cam_world_m (3,), rms_px)``.
    """
    import cv2

    p = np.asarray(p_world_m, np.float64).reshape(-1, 3)
    uv = np.asarray(uv_px, np.float64).reshape(-1, 2)
    assert p.shape[0] == uv.shape[0], f"{p.shape[0]} 3D points but {uv.shape[0]} 2D points"
    ok = np.isfinite(p).all(1) & np.isfinite(uv).all(1)
    p, uv = p[ok], uv[ok]
    if p.shape[0] < 4:
        raise CalibrationError(f"solvePnP needs at least 4 valid 3D-2D correspondences, got {p.shape[0]}")
    _check_spread(p, uv)
    K = np.asarray(K, np.float64)
    dist = np.asarray(dist, np.float64).reshape(-1)
    try:
        found, rvec, tvec = cv2.solvePnP(p, uv, K, dist, flags=cv2.SOLVEPNP_SQPNP)
        if found:
            rvec, tvec = cv2.solvePnPRefineLM(p, uv, K, dist, rvec, tvec,
                                              (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12))
    except cv2.error as exc:
        raise CalibrationError(f"solvePnP failed on these correspondences ({exc.err}); check that the 3D and 2D "
                               "points correspond") from None
    if not found or not (np.isfinite(rvec).all() and np.isfinite(tvec).all()):
        raise CalibrationError("solvePnP found no pose; check that 3D and 2D points correspond and are "
                               "not all collinear")
    proj, _ = cv2.projectPoints(p, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - uv) ** 2, axis=1))))
    return cv2.Rodrigues(rvec)[0], tvec.reshape(3), rms


#: Correspondences beyond these magnitudes are a unit or parsing slip (metres, pixels).
MAX_WORLD_M, MAX_PIXEL = 1e4, 1e6


def _check_spread(p: np.ndarray, uv: np.ndarray) -> None:
    """Refuse correspondences no pose can come from: absurd magnitudes, or 3D / 2D points that are
    (nearly) all the same or on one line (``p (N, 3)`` metres, ``uv (N, 2)`` pixels, finite)."""
    if np.abs(p).max() > MAX_WORLD_M or np.abs(uv).max() > MAX_PIXEL:
        raise CalibrationError(f"a correspondence lies beyond {MAX_WORLD_M:g} m or {MAX_PIXEL:g} px; the 3D points "
                               "must be metres and the 2D points pixels")
    for what, x, tol in (("3D points", p, 1e-6), ("2D points", uv, 1e-3)):
        s = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
        if s.size < 2 or s[1] <= tol * max(1.0, s[0]):
            raise CalibrationError(f"the {what} are all the same or on one line, which fixes no camera pose; "
                                   "give at least 4 points spread over a plane or a volume")


def extrinsics_from_board_image(image_path, board: Board, K, dist, detect_max_px: int = 0):
    """Pose of a camera in the frame of the board seen in one image.

    World frame: z = 0 on the board, z pointing towards the camera's side (up for a board lying on
    the floor), x along a row of corners, y along a column, origin at a corner, the board spanning
    x, y >= 0 (the first detected corner, or the first of the last row when z had to be flipped). Returns ``(R_cam_world, t_cam_world_m, rms_px)``.
    OpenCV may order the corners of a board from either end, so with several cameras check that
    the axes agree (``humar calibrate`` prints the camera positions).
    """
    gray = read_gray(image_path)
    c = find_board_corners(gray, board, detect_max_px)
    if c is None:
        raise CalibrationError(f"{image_path}: the {board.corners_cols_rows[0]}x{board.corners_cols_rows[1]} "
                               "board was not found; check --corners or use --points correspondences")
    R, t, rms = solve_extrinsics(board.object_points_m(), c, K, dist)
    if (-R.T @ t)[2] < 0:
        # camera below the board plane: half a turn about x, origin moved to the first corner of the
        # last row so that the board still spans x, y >= 0: p_new = M p + o, M = diag(1, -1, -1)
        M = np.diag([1.0, -1.0, -1.0])
        o = np.array([0.0, (board.corners_cols_rows[1] - 1) * board.square_m, 0.0])
        R, t = R @ M, t - R @ M @ o
    return R, t, rms


def read_correspondences(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV of 3D-2D correspondences with header ``x_m,y_m,z_m,u_px,v_px`` (extra columns,
    e.g. a ``name``, are ignored; empty or NaN cells mark a point not seen).
    Returns ``(p_world_m (N, 3), uv_px (N, 2))``."""
    path = Path(path)
    cols = ("x_m", "y_m", "z_m", "u_px", "v_px")
    check_input_file(path, "correspondence file")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputFileError(f"{path}: not a CSV file ({exc})") from None
    if not rows or any(c not in rows[0] for c in cols):
        raise InputFileError(f"{path}: expected a header with columns {','.join(cols)} and one row per point")
    try:
        data = np.array([[float(r[c]) if r[c] not in ("", None) else np.nan for c in cols] for r in rows])
    except ValueError as exc:
        raise InputFileError(f"{path}: non-numeric value ({exc})") from None
    return data[:, :3], data[:, 3:]
