"""World frame enforced: every calibration reader gives a Z-up metre world or refuses, naming the option.

References: closed-form rotations (NumPy float64), a scene projected into a rig built in a known Z-up
world and written as cv2.stereoCalibrate's camera-1 frame with cv2.FileStorage, the CMU Panoptic
ground truth (people must stand upright on the floor), the Pose2Sim/Qualisys files (unchanged)."""

from __future__ import annotations

import json
import tomllib

import cv2
import jax
import numpy as np
import pytest

from conftest import require
from humar_jax.camera import model as cameras
from humar_jax.camera.io import (WorldOptions, read_calibration, read_calibration_file, read_calibration_world,
                                 write_calibration_opencv, write_calibration_toml)
from humar_jax.camera.world import change_world, world_from_camera
from humar_jax.cli import main
from humar_jax.conventions import C_WORLD_YUP, UP_AXES, R_world_from_up, world_from_file, world_from_yup
from humar_jax.errors import CalibrationError, ConfigError
from humar_jax.io.trc import read_trc_world
from test_triangulate_cli import N_FRAMES, SKEL, _truth, _write_session

CALIB = "pose2sim_demo/S00_Calibration"
CAM1_WORLD_M = np.array([0.4, -3.0, 1.25])  # camera 1 of the stereo pair, in the scene's Z-up world


def _np(rig):
    return [np.asarray(getattr(rig, k), np.float64) for k in ("K", "dist", "R_cam_world", "t_cam_world_m")]


# ------------------------------------------------------------------------------------------------
# conventions: one proper rotation per up axis
# ------------------------------------------------------------------------------------------------

def test_up_axis_maps_are_proper_rotations_taking_up_to_z():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(5, 3))
    for up in UP_AXES:
        R = R_world_from_up(up)
        axis = float(up[0] + "1") * np.eye(3)["xyz".index(up[1])]
        np.testing.assert_array_equal(R @ axis, [0.0, 0.0, 1.0])
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=0)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_array_equal(world_from_file(p, up), p @ R.T)
    np.testing.assert_array_equal(R_world_from_up("y"), C_WORLD_YUP)  # the one Y-up map, not a second one
    np.testing.assert_array_equal(world_from_file(p, "+y"), world_from_yup(p))
    assert world_from_file(p, "z") is p
    # an OpenCV camera frame (x right, y down, z forward) -> world (x right, y forward, z up)
    np.testing.assert_array_equal(world_from_file(p, "-y"), np.stack([p[:, 0], p[:, 2], -p[:, 1]], -1))
    with pytest.raises(ValueError, match="unknown up axis"):
        R_world_from_up("up")


@pytest.mark.parametrize("pitch_deg", [0.0, 12.0, -5.0])
def test_world_from_camera_recovers_the_world_under_the_camera(pitch_deg):
    """A camera at a known height, pitched down, in a Z-up world; seen from its own frame, the world
    built under it is the original world moved so that the origin is the floor point below it."""
    with jax.enable_x64(True):
        rig = _stereo_rig(pitch_deg)
        R1, t1 = _np(rig)[2][0], _np(rig)[3][0]
        in_cam1 = change_world(rig, R1, t1)  # world := camera 1's frame, as cv2.stereoCalibrate returns it
        R, t = world_from_camera(np.asarray(in_cam1.R_cam_world[0]), np.asarray(in_cam1.t_cam_world_m[0]),
                                 CAM1_WORLD_M[2], pitch_deg)
        back = change_world(in_cam1, R, t)
        shift = np.array([CAM1_WORLD_M[0], CAM1_WORLD_M[1], 0.0])
        np.testing.assert_allclose(_np(back)[2], _np(rig)[2], atol=1e-12)
        np.testing.assert_allclose(np.asarray(back.camera_centres_world_m()),
                                   np.asarray(rig.camera_centres_world_m()) - shift, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# OpenCV stereo YAML (cv2.stereoCalibrate's R, T: camera 1 is the world)
# ------------------------------------------------------------------------------------------------

def _stereo_rig(pitch_deg=0.0):
    """Two cameras 30 cm apart, lenses 1.25 m above the floor, looking along world +y and pitched down."""
    K = cameras.intrinsic_matrix(1200.0, 1200.0, 960.0, 540.0)
    view = np.array([0.0, np.cos(np.radians(pitch_deg)), -np.sin(np.radians(pitch_deg))])
    cams = [cameras.look_at_camera(c, c + view, K, name=f"cam_{i + 1:02d}")
            for i, c in enumerate([CAM1_WORLD_M, CAM1_WORLD_M + [0.3, 0.0, 0.0]])]
    return cameras.stack_cameras(cams)


def _write_stereo_yaml(path, rig):
    K, D, R, t = _np(rig)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    R_21 = R[1] @ R[0].T  # camera 1 -> camera 2, as cv2.stereoCalibrate returns it
    for key, value in dict(K1=K[0], D1=D[0].reshape(1, 5), K2=K[1], D2=D[1].reshape(1, 5), R=R_21,
                           T=(t[1] - R_21 @ t[0]).reshape(3, 1)).items():
        fs.write(key, value)
    fs.release()
    return path


@pytest.fixture(scope="module")
def stereo(tmp_path_factory):
    root = tmp_path_factory.mktemp("stereo")
    rig = _stereo_rig(8.0)
    p_world = _truth() + [CAM1_WORLD_M[0] + 0.15, 0.0, 0.0]  # points 2.5-3.5 m in front, 0-2 m high
    folders = _write_session(root / "pose", rig, p_world)
    return dict(yml=_write_stereo_yaml(root / "stereo.yml", rig), folders=folders, p=p_world, rig=rig)


def _cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return rc, cap


def _triangulate(capsys, stereo, out, *extra):
    return _cli(capsys, "triangulate", "--calib", stereo["yml"], "--pose", *stereo["folders"], "--out", out, *extra)


def test_stereo_yaml_is_refused_without_world_options(stereo, tmp_path, capsys):
    with pytest.raises(CalibrationError, match=r"camera cam_01's frame.*--world-from-camera 1 --floor H"):
        read_calibration(stereo["yml"])
    out = tmp_path / "x.trc"
    rc, cap = _triangulate(capsys, stereo, out)
    assert rc == 2 and cap.err.startswith("error: ") and len(cap.err.strip().splitlines()) == 1, cap.err
    assert "--world-from-camera 1 --floor H" in cap.err and "--calib-up=-y" in cap.err
    assert not out.exists()


@pytest.mark.parametrize("extra, expect", [
    (["--floor", "1.2"], "--floor and --pitch-deg describe the camera of --world-from-camera N"),
    (["--world-from-camera", "1"], "--world-from-camera 1 needs --floor H"),
    (["--world-from-camera", "3", "--floor", "1.2"], "the calibration has cameras 1 to 2"),
    (["--world-from-camera", "1", "--floor", "-1.2"], "--floor must be the camera's height"),
    (["--world-from-camera", "1", "--floor", "1200"], "--floor must be the camera's height"),
    (["--world-from-camera", "1", "--floor", "1.2", "--calib-up=z"], "give one of them"),
    (["--calib-up=up"], "unknown up axis 'up'"),
])
def test_bad_world_options_exit_2(stereo, tmp_path, capsys, extra, expect):
    out = tmp_path / "x.trc"
    rc, cap = _triangulate(capsys, stereo, out, *extra)
    assert rc == 2 and cap.err.startswith("error: ") and expect in cap.err, cap.err
    assert len(cap.err.strip().splitlines()) == 1 and not out.exists()


def test_stereo_yaml_world_from_camera_triangulates_the_scene_in_z_up(stereo, tmp_path, capsys):
    out = tmp_path / "s.trc"
    rc, cap = _triangulate(capsys, stereo, out, "--world-from-camera", 1, "--floor", CAM1_WORLD_M[2],
                           "--pitch-deg", 8.0, "--csv", tmp_path / "s.csv")
    assert rc == 0, cap.err
    assert "warning" not in cap.err and "floor at z = 0" in cap.out
    trc, p_world, _ = read_trc_world(out, up="y")  # the TRC is Pose2Sim's Y-up of the Z-up world
    expected = stereo["p"][:, SKEL.indices(trc.names)] - [CAM1_WORLD_M[0], CAM1_WORLD_M[1], 0.0]
    assert trc.num_frames == N_FRAMES
    np.testing.assert_allclose(p_world, expected, atol=1e-3)  # float32 triangulation, 3-4 m away
    # without --pitch-deg the camera is taken as level: the scene comes out tilted by 8 deg (documented)
    rc, _ = _triangulate(capsys, stereo, tmp_path / "level.trc", "--world-from-camera", 1, "--floor", CAM1_WORLD_M[2])
    assert rc == 0
    _, level, _ = read_trc_world(tmp_path / "level.trc", up="y")
    assert np.abs(level - expected).max() > 0.1


def test_stereo_yaml_calib_up_keeps_camera_height_and_warns(stereo, tmp_path, capsys):
    out = tmp_path / "u.trc"
    rc, cap = _triangulate(capsys, stereo, out, "--calib-up=-y")
    assert rc == 0, cap.err
    assert "warning: the floor of" in cap.err and "--feet-on-floor" in cap.err
    _, p_world, _ = read_trc_world(out, up="y")
    # origin at camera 1, up = its -y: the scene seen from a camera pitched 8 deg down is tilted by 8 deg
    c, s = np.cos(np.radians(8.0)), np.sin(np.radians(8.0))
    R_tilt = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # world (level camera) <- scene world about x
    expected = (stereo["p"][:, SKEL.indices(SKEL.trc_order)] - CAM1_WORLD_M) @ R_tilt.T
    np.testing.assert_allclose(p_world, expected, atol=1e-3)


def test_convert_and_show_a_stereo_yaml(stereo, tmp_path, capsys):
    out = tmp_path / "c.toml"
    rc, cap = _cli(capsys, "calibrate", "convert", stereo["yml"], out)
    assert rc == 2 and "--world-from-camera 1 --floor H" in cap.err and not out.exists()
    rc, cap = _cli(capsys, "calibrate", "show", stereo["yml"])
    assert rc == 0 and "NOT the project's" in cap.out
    with jax.enable_x64(True):
        for extra, floor in (["--world-from-camera", "1", "--floor", "1.25", "--pitch-deg", "8"], True),\
                             (["--calib-up=-y"], False):
            rc, cap = _cli(capsys, "calibrate", "convert", stereo["yml"], out, *extra)
            assert rc == 0, cap.err
            meta = tomllib.loads(out.read_text())["metadata"]
            assert meta["world_up"] == "+z" and meta["floor_known"] is floor
            rig, frame = read_calibration_world(out)  # read back as written: no second conversion
            assert frame.floor_known is floor and frame.up_in_file == "+z"
            direct = read_calibration(stereo["yml"], world=WorldOptions(
                **(dict(from_camera=1, floor_m=1.25, pitch_deg=8.0) if floor else dict(up="-y"))))
            for a, b in zip(_np(rig), _np(direct)):
                np.testing.assert_allclose(a, b, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# other layouts and files that are not Z-up
# ------------------------------------------------------------------------------------------------

def test_files_whose_world_is_not_z_up_are_refused_or_converted(shared_data, tmp_path):
    toml = require(shared_data / CALIB / "Calib_qualisys.toml")
    with jax.enable_x64(True):
        rig = read_calibration(toml)
        # the same cameras in a Y-up world (OpenSim's axes): the cameras then look along the vertical
        yup = change_world(rig, C_WORLD_YUP.T, np.zeros(3))
        path = write_calibration_toml(tmp_path / "yup.toml", yup)
        with pytest.raises(CalibrationError, match=r"cameras are below the floor.*not Z-up.*--calib-up"):
            read_calibration(path)
        for a, b in zip(_np(read_calibration(path, world=WorldOptions(up="y"))), _np(rig)):
            np.testing.assert_allclose(a, b, atol=1e-12)
        # upside down (up = -z): every camera below the floor
        down = change_world(rig, np.diag([1.0, -1.0, -1.0]), np.zeros(3))
        path = write_calibration_opencv(tmp_path / "down.yml", down)
        with pytest.raises(CalibrationError, match="4 of 4 cameras are below the floor.*upside down"):
            read_calibration(path)
        for a, b in zip(_np(read_calibration(path, world=WorldOptions(up="-z"))), _np(rig)):
            np.testing.assert_allclose(a, b, atol=1e-12)
        # a per-camera file whose first camera is the world (identity extrinsics)
        K, D, R, t = _np(rig)
        cam1 = change_world(rig, R[0], t[0])
        path = write_calibration_opencv(tmp_path / "cam1.yml", cam1)
        with pytest.raises(CalibrationError, match="camera cam_01's frame"):
            read_calibration(path)
        assert read_calibration_file(path)[1].camera_frame == 0  # raw reading for intrinsics-only tools
        # intrinsics only (what `humar calibrate intrinsics` writes before `extrinsics`)
        path = write_calibration_toml(tmp_path / "int.toml", cameras.make_rig(K, D, np.tile(np.eye(3), (4, 1, 1)),
                                                                             np.zeros((4, 3)), rig.names, rig.size_wh))
        with pytest.raises(CalibrationError, match="identity extrinsics.*humar calibrate extrinsics"):
            read_calibration(path)
    with pytest.raises(ConfigError, match="--world-from-camera 5"):
        read_calibration(toml, world=WorldOptions(from_camera=5, floor_m=1.0))


def test_pose2sim_and_qualisys_are_unchanged(shared_data):
    """Z-up with the floor at z = 0 already: the rig is the file's, bit for bit (so is triangulation)."""
    with jax.enable_x64(True):
        for name in ("Calib_qualisys.toml", "Calib.qca.txt"):
            path = require(shared_data / CALIB / name)
            rig, frame = read_calibration_world(path)
            raw, _ = read_calibration_file(path)
            for a, b in zip(_np(rig), _np(raw)):
                np.testing.assert_array_equal(a, b)
            assert frame.up_in_file == "+z" and frame.floor_known
            np.testing.assert_array_equal(frame.R_world_file, np.eye(3))


# ------------------------------------------------------------------------------------------------
# CMU Panoptic: y down, centimetres -> Z up, metres; people upright on the floor
# ------------------------------------------------------------------------------------------------

COCO19 = dict(neck=0, nose=1, l_ankle=8, r_ankle=14)


@pytest.mark.parametrize("seq", ["160906_band1", "160906_band2"])
def test_panoptic_is_z_up_metres_with_people_upright_on_the_floor(shared_data, seq):
    calib = require(shared_data / "panoptic" / seq / f"calibration_{seq}.json")
    raw = [c for c in json.loads(calib.read_text())["cameras"] if c["type"] == "hd"]
    with jax.enable_x64(True):
        rig, frame = read_calibration_world(calib)
        assert frame.up_in_file == "-y" and frame.floor_known
        C = np.asarray(rig.camera_centres_world_m())
    C_file_cm = np.stack([-np.asarray(c["R"]).T @ np.asarray(c["t"], float).reshape(3) for c in raw])
    np.testing.assert_allclose(C, world_from_file(C_file_cm / 100.0, "-y"), atol=1e-12)
    assert np.all((C[:, 2] > 0.5) & (C[:, 2] < 3.6))  # the dome's cameras, 0.7-3.4 m above its floor
    soles, heads = [], []
    for f in sorted((shared_data / "panoptic" / seq / "hdPose3d_stage1_coco19").glob("*.json")):
        for body in json.loads(f.read_text())["bodies"]:
            j = np.asarray(body["joints19"], float).reshape(19, 4)  # Y-down cm, confidence
            p = frame.to_world(j[:, :3] / 100.0)
            ok = j[:, 3] > 0.1
            ankles = [p[k, 2] for k in (COCO19["l_ankle"], COCO19["r_ankle"]) if ok[k]]
            top = [p[k, 2] for k in (COCO19["neck"], COCO19["nose"]) if ok[k]]
            if ankles and top:
                assert min(top) > max(ankles) + 0.5  # head above the feet (seated musicians: >= 0.6 m)
                soles += [a - 0.08 for a in ankles]  # an ankle joint is about 8 cm above the sole
                heads += top
    assert len(soles) > 50
    assert np.all(np.abs(soles) < 0.10), (min(soles), max(soles))  # feet on the floor, +-10 cm
    assert 0.7 < np.median(heads) < 1.8
