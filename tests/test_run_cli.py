"""`humar run` on the Pose2Sim demo's real OpenPose JSON: its 3D keypoints equal Pose2Sim's own TRC,
its joint angles follow OpenSim's reference results, every output is there and readable; bad input
is refused with one error line and loses nothing."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from conftest import require
from test_bad_input import refused

from humar_jax.cli import main

PAIRS = {"hip_flexion_r": "hip_flexion_r", "hip_flexion_l": "hip_flexion_l", "knee_flexion_r": "knee_angle_r",
         "knee_flexion_l": "knee_angle_l"}


@pytest.fixture(scope="module")
def demo(shared_data):
    d = shared_data / "pose2sim_demo"
    trial = d / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    return dict(calib=require(d / "S00_Calibration" / "Calib_qualisys.toml"),
                pose=[require(trial / "pose" / f"cam0{c}_json") for c in (1, 2, 3, 4)],
                trc=require(trial / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc"),
                mot=require(d / "S00_P00_SingleParticipant" / "S00_P00_OpenSim_reference"
                            / "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot"))


def _args(demo, out, *extra):
    return ["run", "--calib", demo["calib"], "--pose", *demo["pose"], "--skeleton", "body25b", "--rate", "60",
            "--height", "1.72", "--mass", "70", "--out", out, "--no-progress", *map(str, extra)]


@pytest.fixture(scope="module")
def run_dir(demo, tmp_path_factory, augmenter_weights):
    out = tmp_path_factory.mktemp("run") / "bal"
    assert main([str(a) for a in _args(demo, out, "--calibration-s", "0.5")]) == 0
    return out


def test_run_writes_every_output_and_matches_pose2sim_and_opensim(run_dir, demo):
    from humar_jax.io.mot import mot_column, read_mot
    from humar_jax.io.trc import read_trc_world

    names = {p.name for p in run_dir.iterdir()}
    assert {"bal.trc", "bal_LSTM.trc", "bal.mot", "bal_labels.csv", "summary.json", "summary.png"} <= names
    # the same OpenPose detections triangulate to Pose2Sim's own TRC (Pose2Sim's triangulation defaults)
    ours, xo, _ = read_trc_world(run_dir / "bal.trc")
    ref, xr, _ = read_trc_world(demo["trc"])
    joints = ("RHip", "LHip", "RKnee", "LKnee", "RAnkle", "LAnkle", "RShoulder", "LShoulder", "RElbow", "LElbow")
    n = min(len(xo), len(xr))
    d = np.stack([np.linalg.norm(xo[:n, ours.names.index(j)] - xr[:n, ref.names.index(j)], axis=-1) for j in joints])
    assert np.mean(np.isfinite(d)) > 0.97 and np.nanpercentile(d, 95) < 1e-3
    lstm, xl, _ = read_trc_world(run_dir / "bal_LSTM.trc")
    assert len(lstm.names) == 26 + 43 and "r.ASIS_study" in lstm.names
    # joint angles (causal chain, calibrated on the trial's first 0.5 s, no rescaling) vs OpenSim's
    # reference IK on Pose2Sim's filtered OpenPose chain: measured r 0.93-0.97 for these
    oc, o, _ = read_mot(run_dir / "bal.mot")
    rc, r, _ = read_mot(demo["mot"])
    t, tr = mot_column(oc, o, "time"), mot_column(rc, r, "time")
    for a, b in PAIRS.items():
        ref_deg = np.interp(t, tr, mot_column(rc, r, b), left=np.nan, right=np.nan)
        est = mot_column(oc, o, a)
        ok = np.isfinite(ref_deg) & np.isfinite(est)
        assert ok.sum() > 80 and np.corrcoef(est[ok], ref_deg[ok])[0, 1] > 0.85, a
    with open(run_dir / "bal_labels.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == n and {"lower_label", "upper_frame_label", "flags"} <= set(rows[0])
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["frames"] == n and s["calibration_window"] == [0, 30] and s["points_triangulated"] > 0.95


def test_bad_input_is_refused_and_loses_nothing(demo, tmp_path, capsys):
    out = tmp_path / "out"
    base = _args(demo, out)
    i = base.index("--rate")
    refused(capsys, base[:i] + base[i + 2:], expect="--rate", inputs=demo["pose"])
    refused(capsys, ["run", "--calib", demo["calib"], "--pose", *demo["pose"][:3], "--skeleton", "body25b", "--rate",
                     "60", "--height", "1.72", "--mass", "70", "--out", out], expect="4 cameras")
    refused(capsys, _args(demo, out, "--static-video", demo["calib"]), expect="same kind of input")
    h = base.index("--height")
    refused(capsys, base[:h + 1] + ["172"] + base[h + 2:], expect="height")
    refused(capsys, _args(demo, out, "--vote-threshold", "1.5"), expect="--vote-threshold")
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("x")
    refused(capsys, _args(demo, full), expect="not an empty folder", outputs=[full / "keep.txt"])
    refused(capsys, _args(demo, demo["pose"][0]), expect="--out", inputs=demo["pose"])
    assert not out.exists() and not any(p.name.startswith(".out.partial") for p in tmp_path.iterdir())


def test_run_on_two_real_videos_writes_the_overlay(demo, tmp_path, augmenter_weights, blazepose_models):
    """`humar run --video` (BlazePose, two of the demo's cameras, 40 frame sets): every output, and an
    overlay MP4 of the two views side by side under a banner, one frame per frame set, with the
    triangulated keypoints drawn where the calibration projects them (checked with OpenCV's own
    projection on the written TRC, the ring's colour read back from the video)."""
    import cv2

    from humar_jax.camera.io import read_calibration_world
    from humar_jax.io.trc import read_trc_world

    videos = [require(demo["pose"][c].parent.parent / "videos" / f"cam0{c + 1}.mp4") for c in (0, 1)]
    out = tmp_path / "vid"
    assert main([str(a) for a in ["run", "--calib", demo["calib"], "--video", *videos, "--cameras", "0,1", "--height",
                                  "1.72", "--mass", "70", "--out", out, "--frames", "40", "--calibration-s", "0.3",
                                  "--no-progress"]]) == 0
    assert {"vid.trc", "vid.mot", "summary.json", "overlay.mp4", "pose"} <= {p.name for p in out.iterdir()}
    cap = cv2.VideoCapture(str(out / "overlay.mp4"))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    assert len(frames) == 40
    h, w = frames[0].shape[:2]
    tile_w = int(round(1080 * 480 / 1920))
    assert h == 480 + 30 and w in (2 * tile_w, 2 * tile_w - 1)
    rig, _ = read_calibration_world(demo["calib"])
    names, x, _ = read_trc_world(out / "vid.trc")
    t = 30
    k = names.names.index("RKnee")
    assert np.isfinite(x[t, k]).all()
    cam = rig.subset("0,1", min_cameras=2)
    R, tv, K, dist = (np.asarray(a, np.float64) for a in (cam.R_cam_world, cam.t_cam_world_m, cam.K, cam.dist))
    greens = []
    for v in range(2):
        uv, _ = cv2.projectPoints(x[t, k][None], cv2.Rodrigues(R[v])[0], tv[v], K[v], dist[v])
        u, vv = uv.ravel() * 480 / 1920 + np.array([v * tile_w, 30])
        patch = frames[t][int(vv) - 6:int(vv) + 7, int(u) - 6:int(u) + 7].reshape(-1, 3).astype(int)
        greens.append(np.max(patch[:, 1] - np.maximum(patch[:, 0], patch[:, 2])))  # the ring: green above blue/red
    assert min(greens) > 80, greens
