"""A calibration's world frame -> the project's world (Z up, metres, floor at ``z = 0`` where known).

Every calibration reader says what its file tells about its world (a :class:`FileWorld`: the up
axis as stored, whether the floor is the plane through the origin, or that the world is one
camera's frame, as ``cv2.stereoCalibrate`` returns it). :func:`to_project_world` then either
converts the rig to the project's world by one proper rotation (and a translation when a world is
built under a camera) or refuses, naming the option that fixes it:

* ``WorldOptions(up=...)`` (``--calib-up=-y``): the file's up axis, overriding the format's;
* ``WorldOptions(from_camera=N, floor_m=H, pitch_deg=P)`` (``--world-from-camera N --floor H
  [--pitch-deg P]``): a Z-up world on the floor under camera ``N`` (1-based, file order), whose
  optical centre is ``H`` m above the floor, looking ``P`` degrees below the horizon (default 0:
  level) with its image rows horizontal (no roll). World ``+y`` is the camera's view direction
  projected on the floor, ``+x`` its right, the origin the floor point under its optical centre.

The result, a :class:`WorldFrame`, is kept *beside* the rig, not in it: it never decides a shape,
so as a static pytree field it would only cause recompilations, and it is never traced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from humar_jax.camera.model import CameraRig, make_rig
from humar_jax.conventions import R_world_from_up, canonical_up
from humar_jax.errors import CalibrationError, ConfigError
from humar_jax.validate import check_range

#: A camera whose optical axis is farther than this from the horizontal "looks along the vertical".
MAX_OPTICAL_AXIS_ELEVATION_DEG = 60.0
#: A camera lower than this below ``z = 0`` (the floor, where known) means the world is not Z-up.
BELOW_FLOOR_M = 0.1
#: ``--floor``: a camera's lens height above the floor, m (1 cm up to a 50 m mast).
FLOOR_RANGE_M = (0.01, 50.0)


@dataclass(frozen=True)
class FileWorld:
    """What a calibration file says about its world frame.

    Attributes:
        up: the up axis in the file's coordinates (``"+z"``, ``"-y"``, ...; see
            :data:`humar_jax.conventions.UP_AXES`); ``None`` when the world is a camera's frame.
        floor_known: the floor is the plane through the origin normal to ``up``.
        origin: what the origin is, in words (for messages and ``calibrate show``).
        camera_frame: index (0-based) of the camera whose frame the world is, else ``None``.
        uncalibrated: every camera has identity extrinsics (a file of intrinsics only).
    """

    up: str | None
    floor_known: bool
    origin: str
    camera_frame: int | None = None
    uncalibrated: bool = False

    def metadata(self) -> dict:
        """``[metadata]`` entries that keep this world when the rig is written unchanged (none for a
        camera-frame world: a camera at the origin with identity rotation is recognised again)."""
        if self.up is None:
            return {}
        return {"world_up": self.up, "floor_known": bool(self.floor_known), "world_origin": self.origin}


@dataclass(frozen=True)
class WorldOptions:
    """The user's statement about a calibration's world (CLI: ``--calib-up``, ``--world-from-camera``,
    ``--floor``, ``--pitch-deg``). All ``None``: what the file format says."""

    up: str | None = None
    from_camera: int | None = None
    floor_m: float | None = None
    pitch_deg: float | None = None


@dataclass(frozen=True)
class WorldFrame:
    """How a rig was put into the project's world: ``p_world_m = R_world_file @ p_file_m + t_world_file_m``
    (``p_file_m``: the file's coordinates, converted to metres).

    Attributes:
        up_in_file: the file's up axis (``"+z"``, ``"-y"``) or ``"camera <name>"``.
        floor_known: the floor is at world ``z = 0``; when False only the up axis is known.
        origin: the world origin, in words.
    """

    up_in_file: str
    floor_known: bool
    origin: str
    R_world_file: np.ndarray = field(repr=False, default_factory=lambda: np.eye(3))
    t_world_file_m: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(3))

    def to_world(self, p_file_m) -> np.ndarray:
        """Points ``(..., 3)`` in the file's frame (metres) -> project world ``(..., 3)``, float64."""
        return np.asarray(p_file_m, np.float64) @ self.R_world_file.T + self.t_world_file_m

    def describe(self) -> str:
        """One line: ``world: Z up (file up axis +z), floor at z = 0, origin ...``."""
        floor = "floor at z = 0" if self.floor_known else "floor unknown (z = 0 is not the floor)"
        return f"world: Z up, metres (the file's up: {self.up_in_file}); {floor}; origin: {self.origin}"

    def metadata(self) -> dict:
        """``[metadata]`` entries that let a written calibration be read back in this world."""
        return {"world_up": "+z", "floor_known": bool(self.floor_known), "world_origin": self.origin}


def file_world_from_metadata(meta: dict, default: FileWorld, source: str) -> FileWorld:
    """The world a file states in its metadata (``world_up``, ``floor_known``, ``world_origin``, as
    :meth:`WorldFrame.metadata` writes them), else ``default``."""
    if "world_up" not in meta:
        return default
    try:
        up = canonical_up(meta["world_up"])
    except ValueError as exc:
        raise CalibrationError(f"{source}: metadata world_up: {exc}") from None
    return FileWorld(up=up, floor_known=bool(meta.get("floor_known", default.floor_known)),
                     origin=str(meta.get("world_origin", default.origin)))


def cameras_at_origin(rig: CameraRig, tol: float = 1e-9) -> np.ndarray:
    """``(V,)`` bool: cameras with identity rotation and zero translation (their frame is the world)."""
    R = np.asarray(rig.R_cam_world, np.float64)
    t = np.asarray(rig.t_cam_world_m, np.float64)
    return (np.abs(R - np.eye(3)).max(axis=(1, 2)) < tol) & (np.abs(t).max(axis=1) < tol)


def with_camera_frame_check(rig: CameraRig, world: FileWorld) -> FileWorld:
    """``world`` unless a camera sits at the origin with identity rotation: then the world is its frame
    (a Z-up world would have it looking straight up from the floor), or, if every camera does, the
    file holds intrinsics only."""
    at_origin = cameras_at_origin(rig)
    if world.camera_frame is not None or not at_origin.any():
        return world
    if at_origin.all() and rig.num_views > 1:
        return FileWorld(up=None, floor_known=False, origin="none (no extrinsics)", uncalibrated=True)
    i = int(np.argmax(at_origin))
    return FileWorld(up=None, floor_known=False, origin=f"camera {rig.names[i]}'s optical centre", camera_frame=i)


def change_world(rig: CameraRig, R_new_old, t_new_old_m) -> CameraRig:
    """The same cameras in a new world frame, ``p_new = R_new_old @ p_old + t_new_old_m`` (float64)."""
    A = np.asarray(R_new_old, np.float64)
    b = np.asarray(t_new_old_m, np.float64)
    R = np.asarray(rig.R_cam_world, np.float64) @ A.T  # p_cam = R_old (A^T (p_new - b)) + t_old
    t = np.asarray(rig.t_cam_world_m, np.float64) - R @ b
    return make_rig(np.asarray(rig.K, np.float64), np.asarray(rig.dist, np.float64), R, t, rig.names, rig.size_wh)


def world_from_camera(R_cam_file, t_cam_file_m, floor_m: float, pitch_deg: float = 0.0):
    """``(R_world_file (3, 3), t_world_file_m (3,))`` of a Z-up world on the floor under one camera.

    The camera (pose ``p_cam = R_cam_file @ p_file + t_cam_file_m``) is ``floor_m`` above the floor,
    its optical axis ``pitch_deg`` below the horizon, its image rows horizontal. World: origin on the
    floor under the optical centre, ``+z`` up, ``+y`` the view direction on the floor, ``+x`` its right.
    """
    p = math.radians(pitch_deg)
    c, s = math.cos(p), math.sin(p)
    # columns: the camera's x (right), y (image down), z (optical axis) in the world
    R_world_cam = np.array([[1.0, 0.0, 0.0], [0.0, -s, c], [0.0, -c, -s]])
    assert np.allclose(R_world_cam, R_world_from_up("-y") @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]]))
    R_cf = np.asarray(R_cam_file, np.float64)
    return R_world_cam @ R_cf, R_world_cam @ np.asarray(t_cam_file_m, np.float64) + [0.0, 0.0, float(floor_m)]


def to_project_world(rig: CameraRig, file_world: FileWorld, options: WorldOptions | None = None,
                     source: str = "the calibration") -> tuple[CameraRig, WorldFrame]:
    """Put ``rig`` (in the file's frame, metres) into the project's world, or refuse.

    Raises:
        ConfigError: inconsistent options (``--floor`` without ``--world-from-camera``, ...).
        CalibrationError: the file's world is a camera frame and no option says how to make it Z-up,
            or the result does not look Z-up (cameras looking along the vertical, or all below the
            floor); the message names the option that fixes it.
    """
    o = options or WorldOptions()
    _check_options(o, rig.num_views)
    if o.from_camera is not None:
        i = o.from_camera - 1
        R, t = world_from_camera(rig.R_cam_world[i], rig.t_cam_world_m[i], o.floor_m, o.pitch_deg or 0.0)
        pitch = f", looking {o.pitch_deg:g} deg down" if o.pitch_deg else ", looking horizontally"
        frame = WorldFrame(f"camera {rig.names[i]}", True,
                           f"the floor {o.floor_m:g} m under camera {rig.names[i]}{pitch}", R, t)
        return change_world(rig, R, t), frame
    if o.up is not None:
        up = canonical_up(o.up)
        known = file_world.up is not None and file_world.floor_known
        origin = file_world.origin + ("" if known else " (no floor)")
        frame = WorldFrame(up, known, origin, R_world_from_up(up), np.zeros(3))
        return _rotated(rig, frame), frame
    if file_world.uncalibrated:
        raise CalibrationError(f"{source}: every camera has identity extrinsics (the file holds intrinsics "
                               "only?); calibrate the extrinsics first (`humar calibrate extrinsics`).")
    if file_world.up is None:
        n = file_world.camera_frame
        name = rig.names[n]
        raise CalibrationError(
            f"{source}: the world of this calibration is camera {name}'s frame (x right, y down, z along "
            "its optical axis, as cv2.stereoCalibrate returns it), not a Z-up world with a floor, so "
            "heights, the augmenter's up axis and IK would be wrong. Pass `--world-from-camera "
            f"{n + 1} --floor H` (H: height of {name}'s lens above the floor in metres; add `--pitch-deg P` "
            "if it looks P degrees below the horizon) to build a Z-up world on the floor under it, or "
            f"`--calib-up=-y` to keep {name} as origin with its up direction as up (no floor).")
    frame = WorldFrame(file_world.up, file_world.floor_known, file_world.origin,
                       R_world_from_up(file_world.up), np.zeros(3))
    out = _rotated(rig, frame)
    check_upright(out, frame.floor_known, source, file_world.up)
    return out, frame


def check_upright(rig: CameraRig, floor_known: bool, source: str, up: str = "+z") -> None:
    """Refuse a world that does not look Z-up: most cameras looking more than
    :data:`MAX_OPTICAL_AXIS_ELEVATION_DEG` up or down (a camera's frame taken for the world), or, the
    floor known, a camera more than :data:`BELOW_FLOOR_M` below it (another axis or sign taken for up:
    on the Pose2Sim demo every misreading of its axes puts at least one camera below the floor)."""
    R = np.asarray(rig.R_cam_world, np.float64)
    elevation_deg = np.degrees(np.arcsin(np.clip(R[:, 2, 2], -1.0, 1.0)))  # optical axis vs horizontal
    steep = np.abs(elevation_deg) > MAX_OPTICAL_AXIS_ELEVATION_DEG
    z = np.asarray(rig.camera_centres_world_m(), np.float64)[:, 2]
    hint = (f"If the file's up axis is not {up}, pass it (`--calib-up=-y`, `--calib-up=x`, ...); if the world "
            "is a camera's frame, `--world-from-camera N --floor H`; to accept the file as it is, "
            f"`--calib-up={up}`.")
    if steep.sum() * 2 > len(steep):
        worst = int(np.argmax(np.abs(elevation_deg)))
        raise CalibrationError(
            f"{source}: read with {up} as up, {int(steep.sum())} of {len(steep)} cameras look more than "
            f"{MAX_OPTICAL_AXIS_ELEVATION_DEG:g} deg up or down (camera {rig.names[worst]}: "
            f"{elevation_deg[worst]:+.0f} deg), so the world is most likely not Z-up. {hint}")
    if floor_known and np.any(z < -BELOW_FLOOR_M):
        low = int(np.argmin(z))
        raise CalibrationError(
            f"{source}: read with {up} as up, {int(np.sum(z < -BELOW_FLOOR_M))} of {len(z)} cameras are below "
            f"the floor z = 0 (camera {rig.names[low]}: z = {z[low]:.2f} m), so the world is most likely not Z-up "
            f"(or upside down). {hint}")


def _rotated(rig: CameraRig, frame: WorldFrame) -> CameraRig:
    if np.array_equal(frame.R_world_file, np.eye(3)) and not np.any(frame.t_world_file_m):
        return rig  # already the project's axes: the rig unchanged, bit for bit
    return change_world(rig, frame.R_world_file, frame.t_world_file_m)


def _check_options(o: WorldOptions, num_views: int) -> None:
    if o.up is not None:
        try:
            canonical_up(o.up)
        except ValueError as exc:
            raise ConfigError(f"--calib-up: {exc}") from None
    if o.from_camera is None:
        if o.floor_m is not None or o.pitch_deg is not None:
            raise ConfigError("--floor and --pitch-deg describe the camera of --world-from-camera N; give it too")
        return
    if o.up is not None:
        raise ConfigError("--calib-up and --world-from-camera both define the world; give one of them")
    if not 1 <= o.from_camera <= num_views:
        raise ConfigError(f"--world-from-camera {o.from_camera}: the calibration has cameras 1 to {num_views}")
    if o.floor_m is None:
        raise ConfigError(f"--world-from-camera {o.from_camera} needs --floor H: the height of that camera's "
                          "lens above the floor, in metres")
    check_range("--floor", o.floor_m, *FLOOR_RANGE_M, what="the camera's height above the floor", unit=" m")
    if o.pitch_deg is not None:
        check_range("--pitch-deg", o.pitch_deg, -90.0, 90.0, "down is positive",
                    what="the camera's angle below the horizon", unit=" degrees")
