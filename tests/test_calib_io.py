"""Calibration readers/writers against the real Pose2Sim and Panoptic files, OpenCV FileStorage and
cv2.stereoCalibrate / cv2.projectPoints as independent references; bad input gives clear errors."""

from __future__ import annotations

import json
import tomllib

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from humar_jax.camera.io import (read_calibration, read_calibration_file, read_calibration_world, read_qca,
                                 write_calibration_opencv, write_calibration_toml)
from humar_jax.camera.model import default_stereo_rig, make_rig, project
from humar_jax.errors import CalibrationError, InputFileError

from conftest import require

CALIB = "pose2sim_demo/S00_Calibration"
PANOPTIC = "panoptic/160906_band1"
project_jit = jax.jit(project)


def _np(rig):
    return {k: np.asarray(getattr(rig, k), np.float64) for k in ("K", "dist", "R_cam_world", "t_cam_world_m")}


def _assert_same(a, b, atol):
    na, nb = _np(a), _np(b)
    for k in na:
        np.testing.assert_allclose(na[k], nb[k], rtol=0, atol=atol, err_msg=k)
    assert a.names == b.names and a.size_wh == b.size_wh


@pytest.fixture(scope="module")
def toml_path(shared_data):
    return require(shared_data / CALIB / "Calib_qualisys.toml")


def test_pose2sim_toml_matches_file(toml_path):
    raw = tomllib.loads(toml_path.read_text())
    with jax.enable_x64(True):
        rig = read_calibration(toml_path)
        C = np.asarray(rig.camera_centres_world_m())
    assert rig.names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert rig.size_wh == ((1088, 1920),) * 4  # portrait 1088x1920 as [w, h]
    for i, name in enumerate(rig.names):
        cam = raw[name]
        np.testing.assert_array_equal(np.asarray(rig.K[i]), cam["matrix"])
        np.testing.assert_array_equal(np.asarray(rig.dist[i]), cam["distortions"] + [0.0])
        np.testing.assert_allclose(np.asarray(rig.R_cam_world[i]), cv2.Rodrigues(np.array(cam["rotation"]))[0], atol=1e-15)
        np.testing.assert_array_equal(np.asarray(rig.t_cam_world_m[i]), cam["translation"])
    # Z-up world: every camera is 1.6-2.1 m above the floor, 2.5-4.5 m from the origin
    assert np.all((C[:, 2] > 1.6) & (C[:, 2] < 2.1))
    assert np.all((np.linalg.norm(C, axis=1) > 2.5) & (np.linalg.norm(C, axis=1) < 4.5))


def test_qca_equals_pose2sim_toml(shared_data, toml_path):
    qca = require(shared_data / CALIB / "Calib.qca.txt")
    with jax.enable_x64(True):
        a, b = read_calibration(qca), read_calibration(toml_path)
        # K and distortion are bit-identical; R and t differ only by the Rodrigues round trip
        # and the 17-digit decimal printing of Pose2Sim's TOML (~5e-16)
        _assert_same(a, b, atol=2e-15)
        np.testing.assert_array_equal(np.asarray(a.K), np.asarray(b.K))
        raw = read_qca(qca, pose2sim_distortion=False)
        np.testing.assert_allclose(np.asarray(raw.dist)[:, :4], np.asarray(a.dist)[:, :4] * 64, rtol=1e-12)
        # the camera positions are the Qualisys transform positions (mm -> m)
        np.testing.assert_allclose(np.asarray(a.camera_centres_world_m())[0],
                                   [1.4602323709212087, -1.9091590482454608, 1.8965058524092062], atol=1e-12)


def test_pose2sim_triangulation_reproduced_with_our_cameras(shared_data, toml_path):
    """Pose2Sim's own 3D keypoints are re-triangulated exactly (confidence-weighted DLT, NumPy SVD)
    from the OpenPose detections with our projection matrices ``K [R | t]``, for every keypoint where
    Pose2Sim kept all views: an end-to-end check of our reading of its extrinsics and axes."""
    from humar_jax import skeletons
    from humar_jax.io.trc import read_trc_world

    trial = shared_data / "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
    t, p_world, _ = read_trc_world(require(trial / "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc"))
    with jax.enable_x64(True):
        rig = read_calibration(toml_path)
        P = np.asarray(rig.projection_matrices())
        uv, depth = project_jit(rig, jnp.asarray(p_world[0]))
    assert (np.asarray(depth) > 0).all()
    kps = [np.array(json.loads(require(trial / f"pose-associated/cam0{v + 1}_json/cam0{v + 1}.0000.json")
                               .read_text())["people"][0]["pose_keypoints_2d"]).reshape(-1, 3) for v in range(4)]
    err_mm, reproj_px = [], []
    for j, name in enumerate(t.names):
        k = skeletons.BODY25B.names.index(name)
        A = [c * (P[v, 2] * x - P[v, i]) for v in range(4) for i, x in enumerate(kps[v][k, :2])
             for c in [kps[v][k, 2]] if c >= 0.3]
        X = np.linalg.svd(np.array(A))[2][-1]
        err_mm.append(1000 * np.linalg.norm(X[:3] / X[3] - p_world[0, j]))
        reproj_px += [np.linalg.norm(np.asarray(uv)[j, v] - kps[v][k, :2]) for v in range(4) if kps[v][k, 2] >= 0.3]
    err_mm = np.array(err_mm)
    assert (err_mm < 0.01).sum() >= 10, err_mm  # the others: Pose2Sim dropped a view (> 15 px)
    assert np.median(reproj_px) < 15.0


def test_toml_round_trip(tmp_path, toml_path):
    with jax.enable_x64(True):
        rig = read_calibration(toml_path)
        out = write_calibration_toml(tmp_path / "sub" / "c.toml", rig, metadata={"note": "x"})
        back = read_calibration(out)
        _assert_same(back, rig, atol=1e-15)
        assert tomllib.loads(out.read_text())["metadata"]["note"] == "x"
        sub = read_calibration(out, cameras=["cam_03", "cam_01"])
        assert sub.names == ("cam_03", "cam_01")
        np.testing.assert_array_equal(np.asarray(sub.K[0]), np.asarray(rig.K[2]))
    with pytest.raises(CalibrationError, match="cam_09.*available: cam_01"):
        read_calibration(out, cameras=["cam_09"])


def _stereo_from_cv2(units_scale):
    """Calibrate the default rig with cv2.stereoCalibrate from synthetic board views."""
    rig = default_stereo_rig()
    R0, t0 = np.asarray(rig.R_cam_world, np.float64), np.asarray(rig.t_cam_world_m, np.float64)
    K = np.array(rig.K, np.float64)
    rng = np.random.default_rng(0)
    grid = np.mgrid[0:7, 0:5].T.reshape(-1, 2) * 0.1
    obj = np.concatenate([grid - grid.mean(0), np.zeros((35, 1))], 1)
    objs, im1, im2 = [], [], []
    for _ in range(6):
        Rb = cv2.Rodrigues(rng.normal(0, 0.3, 3) + [np.pi / 2, 0, 0])[0]  # board roughly facing the rig
        p = obj @ Rb.T + [rng.uniform(-0.3, 0.3), rng.uniform(0.5, 1.0), rng.uniform(0.9, 1.5)]
        ims = [cv2.projectPoints(p, cv2.Rodrigues(R0[v])[0], t0[v], K[v], None)[0].astype(np.float32) for v in (0, 1)]
        objs.append((obj * units_scale).astype(np.float32))
        im1.append(ims[0])
        im2.append(ims[1])
    zero = np.zeros(5)
    rms, K1, D1, K2, D2, R, T, E, F = cv2.stereoCalibrate(objs, im1, im2, K[0], zero, K[1], zero, (1920, 1080),
                                                          flags=cv2.CALIB_FIX_INTRINSIC)
    return rig, dict(K1=K1, D1=D1, K2=K2, D2=D2, R=R, T=T, E=E, F=F), rms


@pytest.mark.parametrize("units", [None, "mm"])
def test_opencv_stereo_pair_from_stereocalibrate(tmp_path, units):
    with jax.enable_x64(True):
        rig, nodes, rms = _stereo_from_cv2(1000.0 if units == "mm" else 1.0)
        assert rms < 1e-3
        path = tmp_path / "stereo.yml"
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        for k, v in nodes.items():
            fs.write(k, v)
        fs.release()
        if units == "mm":
            with pytest.raises(CalibrationError, match="--units mm"):
                read_calibration(path)
        with pytest.raises(CalibrationError, match="camera cam_01's frame"):  # not Z-up: tests/test_world.py
            read_calibration(path, units=units)
        back, world = read_calibration_file(path, units=units)  # in the file's frame
        assert world.camera_frame == 0 and world.up is None
        assert back.names == ("cam_01", "cam_02") and back.size_wh == ((1920, 1080), (1920, 1080))
        np.testing.assert_allclose(np.asarray(back.R_cam_world[0]), np.eye(3))
        # camera 1 is the world: a point in camera-1 coordinates projects as the original world point
        p = np.random.default_rng(1).uniform([-0.5, -1.0, 0.1], [0.5, 0.5, 1.8], (20, 3))
        p_cam1 = p @ np.asarray(rig.R_cam_world[0]).T + np.asarray(rig.t_cam_world_m[0])
        uv_ref, _ = project_jit(rig, jnp.asarray(p))
        uv, _ = project_jit(back, jnp.asarray(p_cam1))
        np.testing.assert_allclose(np.asarray(uv), np.asarray(uv_ref), atol=1e-4)
        np.testing.assert_allclose(np.linalg.norm(np.asarray(back.t_cam_world_m[1])), 0.30, atol=1e-6)


def test_opencv_per_camera_layouts(tmp_path, toml_path):
    with jax.enable_x64(True):
        rig = read_calibration(toml_path)
        n = _np(rig)
        # written by our writer (YAML and XML)
        for ext in ("yml", "xml"):
            back = read_calibration(write_calibration_opencv(tmp_path / f"c.{ext}", rig))
            _assert_same(back, rig, atol=1e-15)
        # EasyMocap-style, written by cv2.FileStorage itself: Rodrigues R_, 1x5 dist_, no size
        path = tmp_path / "easymocap.yml"
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        fs.startWriteStruct("names", cv2.FILE_NODE_SEQ)
        for name in rig.names:
            fs.write("", name)
        fs.endWriteStruct()
        for i, name in enumerate(rig.names):
            fs.write(f"K_{name}", n["K"][i])
            fs.write(f"dist_{name}", n["dist"][i].reshape(1, 5))
            fs.write(f"R_{name}", cv2.Rodrigues(n["R_cam_world"][i])[0])
            fs.write(f"T_{name}", n["t_cam_world_m"][i].reshape(3, 1))
        fs.release()
        back = read_calibration(path)
        for k in n:
            np.testing.assert_allclose(_np(back)[k], n[k], atol=1e-12)
        # size unknown: twice the principal point
        assert back.size_wh[0] == (int(round(2 * n["K"][0, 0, 2] + 1)), int(round(2 * n["K"][0, 1, 2] + 1)))
        # OpenCV's calibration-sample layout: one camera, identity extrinsics
        path = tmp_path / "sample.yml"
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        fs.write("image_width", 1088)
        fs.write("image_height", 1920)
        fs.write("camera_matrix", n["K"][0])
        fs.write("distortion_coefficients", n["dist"][0].reshape(5, 1))
        fs.release()
        one, world = read_calibration_file(path)  # its frame is the world: read_calibration refuses it
        assert world.camera_frame == 0
        assert one.size_wh == ((1088, 1920),)
        np.testing.assert_array_equal(np.asarray(one.K[0]), n["K"][0])
        # a rational (8-term) model is refused
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        fs.write("camera_matrix", n["K"][0])
        fs.write("distortion_coefficients", np.array([0.1, 0.01, 0, 0, 0, 0.2, 0, 0]))
        fs.release()
        with pytest.raises(CalibrationError, match="rational"):
            read_calibration(path)


def test_panoptic_projection_matches_cv2(shared_data):
    calib_path = require(shared_data / PANOPTIC / "calibration_160906_band1.json")
    raw = [c for c in json.loads(calib_path.read_text())["cameras"] if c["type"] == "hd"]
    joints = []
    for f in sorted((shared_data / PANOPTIC / "hdPose3d_stage1_coco19").glob("*.json"))[:3]:
        for body in json.loads(f.read_text())["bodies"]:
            j = np.array(body["joints19"]).reshape(-1, 4)  # x, y, z (cm), confidence
            joints.append(j[j[:, 3] > 0.1, :3])
    p_cm = np.concatenate(joints)
    with jax.enable_x64(True):
        rig, frame = read_calibration_world(calib_path)  # Panoptic's y-down cm -> Z-up metres
        assert rig.num_views == len(raw) == 31 and rig.names[0] == "00_00"
        uv, depth = project_jit(rig, jnp.asarray(frame.to_world(p_cm / 100.0)))
        uv = np.asarray(uv)
    for v, c in enumerate(raw):
        ref, _ = cv2.projectPoints(p_cm, cv2.Rodrigues(np.array(c["R"]))[0], np.array(c["t"], float),
                                   np.array(c["K"], float), np.array(c["distCoef"], float))
        np.testing.assert_allclose(uv[:, v], ref.reshape(-1, 2), rtol=0, atol=1e-7)
    W = np.array(rig.size_wh, float)
    inside = (uv >= 0).all(-1) & (uv[..., 0] < W[:, 0]) & (uv[..., 1] < W[:, 1]) & (np.asarray(depth) > 0)
    assert (inside.mean(0) == 1.0).sum() >= 5 and inside.mean() > 0.85
    # camera selection reaches VGA cameras too
    vga = read_calibration(calib_path, cameras=["01_01", "00_03"])
    assert vga.size_wh == ((640, 480), (1920, 1080))


def test_millimetres_refused_and_converted(tmp_path, toml_path):
    with jax.enable_x64(True):
        rig = read_calibration(toml_path)
        mm = make_rig(_np(rig)["K"], _np(rig)["dist"], _np(rig)["R_cam_world"], 1000.0 * _np(rig)["t_cam_world_m"],
                      rig.names, rig.size_wh)
        path = write_calibration_toml(tmp_path / "mm.toml", mm)
        with pytest.raises(CalibrationError, match=r"millimetres.*--units mm"):
            read_calibration(path)
        _assert_same(read_calibration(path, units="mm"), rig, atol=1e-12)
        with pytest.raises(CalibrationError, match="unknown length unit"):
            read_calibration(path, units="inch")


def test_non_rotation_refused(tmp_path, toml_path):
    text = toml_path.read_text()
    raw = tomllib.loads(text)
    R = cv2.Rodrigues(np.array(raw["cam_02"]["rotation"]))[0]
    bad = text.replace(f"rotation = {text.split('rotation = ')[2].splitlines()[0]}",
                       "rotation = " + json.dumps((2.0 * R).tolist()), 1)
    path = tmp_path / "scaled.toml"
    path.write_text(bad)
    with pytest.raises(CalibrationError, match=r"cam_02.*not a rotation.*re-orthonormalise"):
        read_calibration(path)
    calib = json.loads(require(toml_path.parents[2] / PANOPTIC / "calibration_160906_band1.json").read_text())
    hd = next(c for c in calib["cameras"] if c["type"] == "hd")
    hd["R"] = (np.array(hd["R"]) @ np.diag([1, 1, -1])).tolist()
    path = tmp_path / "calibration_x.json"
    path.write_text(json.dumps(calib))
    with pytest.raises(CalibrationError, match="reflection"):
        read_calibration(path)


def test_bad_files_named_in_errors(tmp_path, toml_path, shared_data):
    missing = tmp_path / "nope.toml"
    with pytest.raises(InputFileError, match="not found.*nope.toml"):
        read_calibration(missing)
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    with pytest.raises(InputFileError, match="empty.*empty.toml"):
        read_calibration(empty)
    text = toml_path.read_text()
    cut = tmp_path / "cut.toml"
    cut.write_text(text[: len(text) // 3])
    with pytest.raises(InputFileError, match="cut.toml"):
        read_calibration(cut)
    fish = tmp_path / "fish.toml"
    fish.write_text(text.replace("fisheye = false", "fisheye = true", 1))
    with pytest.raises(CalibrationError, match="fisheye"):
        read_calibration(fish)
    short = tmp_path / "short.toml"
    short.write_text(text.replace("distortions = [", "distortions = [ 0.0, 0.0] #", 1))
    with pytest.raises(InputFileError, match=r"short.toml, camera \[cam_01\]: distortions"):
        read_calibration(short)
    for name, src in (("cut.qca.txt", shared_data / CALIB / "Calib.qca.txt"),
                      ("calibration_cut.json", shared_data / PANOPTIC / "calibration_160906_band1.json"),
                      ("cut.yml", None)):
        body = require(src).read_text() if src else "%YAML:1.0\n---\nK1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 3"
        path = tmp_path / name
        path.write_text(body[: len(body) // 2] if src else body)
        with pytest.raises(InputFileError, match=name.replace(".", r"\.")):
            read_calibration(path)
    rot = tmp_path / "rot.qca.txt"
    rot.write_text(require(shared_data / CALIB / "Calib.qca.txt").read_text().replace('viewrotation="0"', 'viewrotation="90"', 1))
    with pytest.raises(CalibrationError, match="cam_01.*viewrotation"):
        read_calibration(rot)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    rig = read_calibration(toml_path)
    for dst in ("c.toml", "c.yml"):
        with pytest.raises(InputFileError, match=f"cannot write .*{dst}"):
            (write_calibration_toml if dst.endswith("toml") else write_calibration_opencv)(blocker / dst, rig)
    with pytest.raises(InputFileError, match="unknown calibration format"):
        p = tmp_path / "calib.txt"
        p.write_text("x")
        read_calibration(p)
