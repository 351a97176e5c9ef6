"""BlazePose through LiteRT (humar_jax.pose.blazepose): MediaPipe's anchors, box decoding, weighted
NMS and ROI rule against closed forms, and the detector + landmark tracker on the Pose2Sim demo's
real videos against its OpenPose detections (an independent detector)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from conftest import require

from humar_jax.pose import blazepose as BP

TRIAL = Path("pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial")


def test_anchors_decoding_nms_and_roi_closed_forms():
    a = BP.ssd_anchors()
    assert a.shape == (2254, 2)  # 28^2 x 2 + 14^2 x 2 + 7^2 x 6
    np.testing.assert_allclose(a[0], [0.5 / 28, 0.5 / 28])
    np.testing.assert_allclose(a[1], a[0])
    np.testing.assert_allclose(a[2], [1.5 / 28, 0.5 / 28])
    np.testing.assert_allclose(a[1568], [0.5 / 14, 0.5 / 14])
    np.testing.assert_allclose(a[1960:1966], np.tile([0.5 / 7, 0.5 / 7], (6, 1)))  # three stride-32 layers share a cell
    np.testing.assert_allclose(a[-1], [6.5 / 7, 6.5 / 7])
    raw = np.zeros((2254, 12))
    logits = np.full(2254, -10.0)
    raw[5] = [22.4, -11.2, 44.8, 67.2, 0, 0, 2.24, 2.24, 0, 0, 0, 0]
    logits[5] = 2.0
    det = BP.decode_detections(raw, logits, a)
    assert det.shape == (1, 13)
    cx, cy = a[5, 0] + 0.1, a[5, 1] - 0.05
    np.testing.assert_allclose(det[0, :5], [1 / (1 + np.exp(-2)), cx - 0.1, cy - 0.15, cx + 0.1, cy + 0.15])
    np.testing.assert_allclose(det[0, 5:9], [a[5, 0], a[5, 1], a[5, 0] + 0.01, a[5, 1] + 0.01])
    boxes = np.array([[0.9, 0, 0, 1, 1] + [0] * 8, [0.6, 0.1, 0, 1.1, 1] + [1] * 8, [0.8, 5, 5, 6, 6] + [2] * 8])
    out = BP.weighted_nms(boxes)
    assert len(out) == 2 and out[0, 0] == 0.9 and out[1, 0] == 0.8
    np.testing.assert_allclose(out[0, 1:5], (0.9 * boxes[0, 1:5] + 0.6 * boxes[1, 1:5]) / 1.5)
    np.testing.assert_allclose(out[0, 5:], 0.6 / 1.5)
    c, size, rot = BP.roi_from_points((100, 200), (100, 100))  # k1 straight above k0: upright, no turn
    assert size == pytest.approx(2 * 100 * 1.25) and rot == pytest.approx(0.0) and tuple(c) == (100, 200)
    assert BP.roi_from_points((0, 0), (10, 0))[2] == pytest.approx(np.pi / 2)  # to the right: a quarter turn
    assert BP.roi_from_points((0, 0), (0, 10))[2] == pytest.approx(-np.pi)  # upside down: wrapped to [-pi, pi)


def test_halpe26_map_takes_derives_and_flags_missing():
    from humar_jax.skeletons import HALPE26

    lm = np.zeros((33, 5))
    lm[:, 0], lm[:, 1], lm[:, 3], lm[:, 4] = np.arange(33), 100 + np.arange(33), 0.9, 0.5
    lm[12, 3] = 0.2
    xy, conf = BP.to_halpe26(lm)
    n = HALPE26.names
    np.testing.assert_allclose(xy[n.index("RShoulder")], [12, 112])
    np.testing.assert_allclose(xy[n.index("LBigToe")], [31, 131])
    np.testing.assert_allclose(xy[n.index("Neck")], [11.5, 111.5])
    np.testing.assert_allclose(xy[n.index("RSmallToe")], xy[n.index("RBigToe")])  # one toe point in BlazePose
    assert conf[n.index("Neck")] == pytest.approx(0.1) and conf[n.index("Nose")] == pytest.approx(0.45)
    for m in BP.MISSING:
        assert np.isnan(xy[n.index(m)]).all() and conf[n.index(m)] == 0


def test_tracker_on_real_video_against_openpose(blazepose_models, shared_data):
    trial = require(shared_data / TRIAL)
    for cam in ("cam01", "cam03"):
        bp = BP.BlazePose(blazepose_models)
        cap = cv2.VideoCapture(str(require(trial / "videos" / f"{cam}.mp4")))
        rel = []
        for f in range(60):
            ok, img = cap.read()
            assert ok
            lm, flag = bp(img)
            assert lm is not None and flag > 0.5, (cam, f, flag)
            people = [np.array(p["pose_keypoints_2d"]).reshape(-1, 3) for p in
                      json.loads(require(trial / "pose" / f"{cam}_json" / f"{cam}.{f:04d}.json").read_text())["people"]]
            P = max(people, key=lambda k: np.ptp(k[k[:, 2] > 0.3, 1]) if (k[:, 2] > 0.3).sum() > 2 else 0)
            d = np.linalg.norm(lm[list(range(11, 17)) + list(range(23, 29)), :2] - P[5:17, :2], axis=1)
            rel.append(np.where(P[5:17, 2] > 0.3, d / np.ptp(P[P[:, 2] > 0.3, 1]), np.nan))
        cap.release()
        rel = np.array(rel)
        assert bp.detections <= 2, bp.detections  # detected once, then tracked from its own landmarks
        # measured: median 2.3 / 2.8 %, p90 4.1 / 5.6 % of the body's height (OpenPose's joints differ too)
        assert np.nanmedian(rel) < 0.05 and np.nanpercentile(rel, 90) < 0.10, (cam, np.nanmedian(rel))
    assert BP.BlazePose(blazepose_models)(np.zeros((480, 640, 3), np.uint8))[0] is None  # nobody


def test_views_in_parallel_and_decoding_ahead_change_nothing(blazepose_models, shared_data):
    """Two views' BlazePose in worker threads, frames decoded ahead by a reader thread: the same
    keypoints as one thread doing one view after the other on the same real frame sets."""
    from humar_jax.pose.estimate import PoseEstimator
    from humar_jax.pose.video import VideoSet, prefetch

    trial = require(shared_data / TRIAL)
    paths = [require(trial / "videos" / f"cam0{c}.mp4") for c in (1, 2)]
    runs = []
    for parallel in (False, True):
        videos = VideoSet(paths)
        est = PoseEstimator("blazepose", 2, models=blazepose_models, parallel=parallel)
        frames = prefetch(videos.frames(12)) if parallel else videos.frames(12)
        runs.append([(t, *est(images)) for _, t, images in frames])
        videos.close(), est.close()
    assert len(runs[0]) == len(runs[1]) == 12
    for (t0, xy0, c0), (t1, xy1, c1) in zip(*runs):
        np.testing.assert_array_equal(t0, t1)
        np.testing.assert_array_equal(xy0, xy1)
        np.testing.assert_array_equal(c0, c1)
    assert np.isfinite(runs[1][-1][1]).sum() > 40  # both people found (not two empty results)
    with pytest.raises(ValueError, match="at most once"):
        PoseEstimator("blazepose", 2, models=blazepose_models)([np.zeros((8, 8, 3), np.uint8)] * 2, views=[0, 0])


def test_prefetch_order_errors_and_early_stop():
    import threading
    import time

    from humar_jax.pose.video import prefetch

    assert list(prefetch(iter(range(100)), depth=3)) == list(range(100))

    def failing():
        yield 1
        yield 2
        raise OSError("disk gone")

    got = []
    with pytest.raises(OSError, match="disk gone"):
        for x in prefetch(failing()):
            got.append(x)
    assert got == [1, 2]  # raised where it happened, after the items before it

    pulled = []

    def endless():
        i = 0
        while True:
            pulled.append(i)
            yield i
            i += 1

    before = threading.active_count()
    for x in prefetch(endless(), depth=2):
        if x == 5:
            break
    time.sleep(0.2)
    assert threading.active_count() == before  # the reader stopped when the loop was left
    assert len(pulled) <= 5 + 1 + 2 + 1  # it read at most depth ahead (plus the item in its hands)
    with pytest.raises(ValueError, match="depth"):
        next(prefetch(iter([]), depth=0))
