"""Checkerboard detection, intrinsics and solvePnP extrinsics: on rendered boards (exact corner
positions known in closed form) and on the real Pose2Sim demo images against Qualisys' calibration;
and the `humar calibrate` CLI end to end."""

from __future__ import annotations

import tomllib

import cv2
import numpy as np
import pytest

from humar_jax.camera.io import read_calibration
from humar_jax.camera.checkerboard import (Board, IntrinsicsConfig, calibrate_intrinsics, extrinsics_from_board_image,
                                    find_board_corners, list_images, read_correspondences, solve_extrinsics)
from humar_jax.cli import main
from humar_jax.errors import CalibrationError, ConfigError, InputFileError

from conftest import require

CALIB = "pose2sim_demo/S00_Calibration"
BOARD = Board(corners_cols_rows=(4, 7), square_m=0.06)  # the demo's Config.toml: [4, 7], 60 mm
K_SYN = np.array([[1200.0, 0, 639.5], [0, 1200.0, 479.5], [0, 0, 1]])


def _render(board: Board, R, t, K, size_wh=(1280, 960), s_px=40, margin=40, seed=0):
    """A grey image of ``board`` seen by camera ``(R, t, K)`` (no distortion) and the exact image
    positions ``(N, 2)`` of its inner corners, in OpenCV's order, pixel-centre convention."""
    c, r = board.corners_cols_rows
    tex = np.full((2 * margin + (r + 1) * s_px, 2 * margin + (c + 1) * s_px), 255, np.uint8)
    for i in range(r + 1):
        for j in range(c + 1):
            if (i + j) % 2 == 0:
                tex[margin + i * s_px: margin + (i + 1) * s_px, margin + j * s_px: margin + (j + 1) * s_px] = 0
    # texture pixel (X, Y) -> board metres; corner (0, 0) at X = margin + s_px - 0.5
    x0 = margin + s_px - 0.5
    A = np.array([[board.square_m / s_px, 0, -x0 * board.square_m / s_px],
                  [0, board.square_m / s_px, -x0 * board.square_m / s_px], [0, 0, 1]])
    H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
    img = cv2.warpPerspective(tex, H, size_wh, flags=cv2.INTER_LINEAR, borderValue=180)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    img = np.clip(img + np.random.default_rng(seed).normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    uv, _ = cv2.projectPoints(board.object_points_m(), cv2.Rodrigues(R)[0], t, K, None)
    return img, uv.reshape(-1, 2)


def _pose(rvec, t):
    return cv2.Rodrigues(np.asarray(rvec, float))[0], np.asarray(t, float)


def test_board_object_points():
    p = BOARD.object_points_m()
    assert p.shape == (28, 3) and np.all(p[:, 2] == 0)
    np.testing.assert_allclose(p[1] - p[0], [0.06, 0, 0])  # x runs along a row of 4 corners
    np.testing.assert_allclose(p[4] - p[0], [0, 0.06, 0])
    np.testing.assert_allclose(p[-1], [0.18, 0.36, 0])
    with pytest.raises(ConfigError):
        Board((1, 7), 0.06)


@pytest.mark.parametrize("detect_max_px", [0, 640])
def test_corners_on_rendered_board(detect_max_px):
    R, t = _pose([0.3, -0.4, 0.1], [-0.1, -0.2, 0.9])
    img, uv = _render(BOARD, R, t, K_SYN)
    found = find_board_corners(img, BOARD, detect_max_px=detect_max_px)
    assert found is not None and found.shape == (28, 2)
    if np.linalg.norm(found[0] - uv[0]) > np.linalg.norm(found[0] - uv[-1]):
        found = found[::-1]  # OpenCV may start from the opposite corner
    np.testing.assert_allclose(found, uv, atol=0.1)
    assert find_board_corners(np.full_like(img, 128), BOARD) is None


@pytest.mark.parametrize("rvec", [[2.5, 0.2, -0.3], [0.4, -0.3, 0.2]])  # camera above / below the board's z
def test_extrinsics_from_rendered_board(tmp_path, rvec):
    R, t = _pose(rvec, [-0.1, 0.1, 1.2])
    img, uv = _render(BOARD, R, t, K_SYN)
    cv2.imwrite(str(tmp_path / "b.png"), img)
    R_est, t_est, rms = extrinsics_from_board_image(tmp_path / "b.png", BOARD, K_SYN, np.zeros(5))
    assert rms < 0.1
    np.testing.assert_allclose(R_est @ R_est.T, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R_est), 1.0, atol=1e-9)
    C_est = -R_est.T @ t_est
    assert C_est[2] > 0  # world z towards the camera
    centre = BOARD.object_points_m().mean(0)
    np.testing.assert_allclose(np.linalg.norm(C_est - centre), np.linalg.norm(-R.T @ t - centre), atol=2e-3)
    # the board's corners at (a s, b s, 0), a, b >= 0, in the new world frame project onto the true corners
    proj = cv2.projectPoints(BOARD.object_points_m(), cv2.Rodrigues(R_est)[0], t_est, K_SYN, None)[0].reshape(-1, 2)
    d = np.linalg.norm(proj[:, None] - uv[None], axis=-1)
    assert d.min(axis=1).max() < 0.1


def test_solve_extrinsics_recovers_qualisys_pose(shared_data):
    rig = read_calibration(require(shared_data / CALIB / "Calib_qualisys.toml"))
    cfg = tomllib.loads(require(shared_data / "pose2sim_demo/Config.toml").read_text())
    p = np.array(cfg["calibration"]["calculate"]["extrinsics"]["scene"]["object_coords_3d"], float)
    for v in range(rig.num_views):
        K, d = np.asarray(rig.K[v], float), np.asarray(rig.dist[v], float)
        R, t = np.asarray(rig.R_cam_world[v], float), np.asarray(rig.t_cam_world_m[v], float)
        uv = cv2.projectPoints(p, cv2.Rodrigues(R)[0], t, K, d)[0].reshape(-1, 2)
        R_est, t_est, rms = solve_extrinsics(p, uv, K, d)
        np.testing.assert_allclose(R_est, R, atol=1e-5)
        np.testing.assert_allclose(t_est, t, atol=1e-5)
        assert rms < 1e-3
    with pytest.raises(CalibrationError, match="at least 4"):
        solve_extrinsics(p[:3], uv[:3], K, d)


def test_intrinsics_on_real_images_near_qualisys(shared_data):
    folder = require(shared_data / CALIB / "intrinsics/int_cam01_img")
    q = read_calibration(shared_data / CALIB / "Calib_qualisys.toml")
    files = [list_images(folder)[i] for i in (0, 2, 3)]
    res = calibrate_intrinsics(files, BOARD, IntrinsicsConfig(progress=False))
    assert res.size_wh == (1088, 1920) and len(res.used) == 3 and res.rms_px < 0.5
    fq = float(q.K[0, 0, 0])
    assert abs(res.K[0, 0] / fq - 1) < 0.02 and abs(res.K[1, 1] / fq - 1) < 0.02
    assert abs(res.K[0, 2] - 544) < 60 and abs(res.K[1, 2] - 960) < 60  # near the image centre
    assert res.dist[4] == 0.0  # k3 fixed
    with pytest.raises(CalibrationError, match="found in only 0 of 3"):
        calibrate_intrinsics(files, Board((5, 9), 0.06), IntrinsicsConfig(progress=False))


def test_cli_calibrate_intrinsics_and_extrinsics(shared_data, tmp_path, capsys):
    src = require(shared_data / CALIB / "intrinsics/int_cam02_img")
    qualisys = shared_data / CALIB / "Calib_qualisys.toml"
    folder = tmp_path / "int_cam02_img"
    folder.mkdir()
    for f in sorted(src.glob("*.jpg"))[3:]:  # 04..07; the board is not found in 06
        (folder / f.name).symlink_to(f)
    out = tmp_path / "calib.toml"
    rc = main(["calibrate", "intrinsics", "--images", str(folder), "--corners", "4", "7", "--square-mm", "60",
               "--out", str(out), "--names", "cam_02", "--update", str(qualisys)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "cam02_06_int.jpg" in captured.err and "board not found" in captured.err
    q, new = read_calibration(qualisys), read_calibration(out)
    assert abs(float(new.K[1, 0, 0]) / float(q.K[1, 0, 0]) - 1) < 0.03
    np.testing.assert_array_equal(np.asarray(new.K[0]), np.asarray(q.K[0]))  # other cameras kept
    np.testing.assert_allclose(np.asarray(new.t_cam_world_m), np.asarray(q.t_cam_world_m), atol=1e-6)

    # extrinsics from 3D-2D correspondences (the demo's scene points, projected by Qualisys' cameras)
    cfg = tomllib.loads(require(shared_data / "pose2sim_demo/Config.toml").read_text())
    p = np.array(cfg["calibration"]["calculate"]["extrinsics"]["scene"]["object_coords_3d"], float)
    csvs = []
    for v in range(q.num_views):
        K, d = np.asarray(new.K[v], float), np.asarray(new.dist[v], float)
        uv = cv2.projectPoints(p, cv2.Rodrigues(np.asarray(q.R_cam_world[v], float))[0],
                               np.asarray(q.t_cam_world_m[v], float), K, d)[0].reshape(-1, 2)
        path = tmp_path / f"cam{v + 1}.csv"
        rows = ["name,x_m,y_m,z_m,u_px,v_px"] + [f"p{i},{a},{b},{c},{float(u)!r},{float(w)!r}" for i, ((a, b, c), (u, w))
                                                 in enumerate(zip(p, uv))]
        path.write_text("\n".join(rows) + "\n")
        csvs.append(str(path))
    np.testing.assert_allclose(read_correspondences(csvs[0])[0], p)
    out2 = tmp_path / "calib_ext.toml"
    rc = main(["calibrate", "extrinsics", "--calib", str(out), "--points", *csvs, "--out", str(out2)])
    assert rc == 0
    ext = read_calibration(out2)
    np.testing.assert_allclose(np.asarray(ext.camera_centres_world_m()), np.asarray(q.camera_centres_world_m()),
                               atol=1e-4)

    # user errors: exit status 2 with a message, no traceback
    assert main(["calibrate", "intrinsics", "--images", str(tmp_path / "none"), "--corners", "4", "7",
                 "--square-mm", "60", "--out", str(tmp_path / "x.toml")]) == 2
    assert "image folder not found" in capsys.readouterr().err
    assert main(["calibrate", "extrinsics", "--calib", str(out), "--points", csvs[0], "--out", str(out2)]) == 2
    assert "1 point files for 4 cameras" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    assert main(["calibrate", "extrinsics", "--calib", str(out), "--points", str(bad), "--cameras", "cam_01",
                 "--out", str(out2)]) == 2
    assert "x_m,y_m,z_m,u_px,v_px" in capsys.readouterr().err
    with pytest.raises(InputFileError):
        list_images(tmp_path / "nothing_here")


def test_cli_extrinsics_from_board_images(tmp_path, capsys):
    """`humar calibrate extrinsics --board-images`: each camera's distance to the board centre is the
    rendered truth (frame-independent), the intrinsics are kept, and a missing --corners is refused."""
    from humar_jax.camera.io import write_calibration_toml
    from humar_jax.camera.model import make_rig

    poses = [_pose([2.5, 0.2, -0.3], [-0.1, 0.1, 1.2]), _pose([2.3, -0.3, 0.2], [-0.05, 0.15, 1.0])]
    images = []
    for i, (R, t) in enumerate(poses):
        img, _ = _render(BOARD, R, t, K_SYN, seed=i)
        images.append(tmp_path / f"cam{i + 1}.png")
        cv2.imwrite(str(images[-1]), img)
    calib = write_calibration_toml(tmp_path / "int.toml", make_rig(
        [K_SYN] * 2, np.zeros((2, 5)), [np.eye(3)] * 2, np.zeros((2, 3)), ("a", "b"), [(1280, 960)] * 2))
    out = tmp_path / "ext.toml"
    args = ["calibrate", "extrinsics", "--calib", str(calib), "--board-images", *map(str, images), "--out", str(out)]
    assert main(args) == 2 and "--corners" in capsys.readouterr().err
    assert main([*args, "--corners", "4", "7", "--square-mm", "60"]) == 0
    assert "rms_px" in capsys.readouterr().out
    rig = read_calibration(out)
    np.testing.assert_allclose(np.asarray(rig.K), [K_SYN] * 2, atol=1e-9)
    centre = BOARD.object_points_m().mean(0)
    C = np.asarray(rig.camera_centres_world_m(), float)
    for (R, t), c in zip(poses, C):
        np.testing.assert_allclose(np.linalg.norm(c - centre), np.linalg.norm(-R.T @ t - centre), atol=2e-3)
        assert c[2] > 0  # z towards the cameras
