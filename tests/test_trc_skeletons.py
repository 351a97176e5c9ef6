"""TRC I/O and keypoint sets, against the real Pose2Sim and OpenCap files."""

from __future__ import annotations

import numpy as np
import pytest

from humar_jax import skeletons
from humar_jax.io import trc
from humar_jax.errors import InputFileError

from conftest import import_opensim, require

P2S_TRC = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc"


def test_read_pose2sim_trc_and_axes(shared_data):
    t, p_world, up = trc.read_trc_world(require(shared_data / P2S_TRC))
    assert up == "y"
    assert t.names == skeletons.BODY25B.trc_order
    assert p_world.shape == (100, 21, 3) and t.rate_hz == 60
    # Z-up world: the head is above the ankles by roughly a stature's worth.
    head_z = p_world[:, t.names.index("Head"), 2]
    ankle_z = np.minimum(p_world[:, t.names.index("RAnkle"), 2], p_world[:, t.names.index("LAnkle"), 2])
    assert np.all(head_z - ankle_z > 1.2)  # the subject balances on one foot: take the lower ankle
    # Pose2Sim's documented convention: TRC (x, y, z) = world (y, z, x).
    np.testing.assert_array_equal(t.xyz[..., 0], p_world[..., 1])
    np.testing.assert_array_equal(t.xyz[..., 1], p_world[..., 2])
    np.testing.assert_array_equal(t.xyz[..., 2], p_world[..., 0])


def test_trc_round_trip_with_nan(tmp_path):
    rng = np.random.default_rng(0)
    p = rng.normal(size=(7, 3, 3))
    p[2, 1] = np.nan
    for up in ("y", "z"):
        path = trc.write_trc(tmp_path / f"x_{up}.trc", ["Head", "RAnkle", "LAnkle"], p, 30.0, up=up)
        t, back, _ = trc.read_trc_world(path, up=up)
        np.testing.assert_allclose(back, p, rtol=0, atol=1e-15, equal_nan=True)
        assert t.rate_hz == 30.0 and t.frame_numbers[0] == 1


def test_trc_mm_units_are_converted(tmp_path):
    p = np.ones((2, 2, 3))
    path = trc.write_trc(tmp_path / "mm.trc", ["Head", "RAnkle"], p, 60.0, up="z", units="mm")
    _, back, _ = trc.read_trc_world(path, up="z")
    np.testing.assert_allclose(back, p)


def test_truncated_and_missing_trc(tmp_path):
    p = np.zeros((5, 1, 3))
    path = trc.write_trc(tmp_path / "t.trc", ["Head"], p, 60.0)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-2]) + "\n")
    with pytest.raises(InputFileError, match="truncated"):
        trc.read_trc(path)
    with pytest.raises(InputFileError, match="not found"):
        trc.read_trc(tmp_path / "nope.trc")
    (tmp_path / "bad.trc").write_text("hello\n")
    with pytest.raises(InputFileError, match="not a TRC"):
        trc.read_trc(tmp_path / "bad.trc")


def test_keypoint_sets():
    assert skeletons.HALPE26.size == 26 and skeletons.COCO17.size == 17 and skeletons.BODY25B.size == 25
    assert skeletons.COCO17.names == skeletons.HALPE26.names[:17]
    # Mirroring twice is the identity, and swaps LHip/RHip.
    for s in skeletons.SKELETONS.values():
        perm = s.flip_permutation
        np.testing.assert_array_equal(perm[perm], np.arange(s.size))
        assert perm[s.index("LHip")] == s.index("RHip")
    x = np.arange(25 * 2, dtype=float).reshape(25, 2)
    common = skeletons.to_set(x, skeletons.BODY25B)
    np.testing.assert_array_equal(common[skeletons.HALPE26.index("RWrist")], x[skeletons.BODY25B.index("RWrist")])
    np.testing.assert_allclose(
        common[skeletons.HALPE26.index("Hip")],
        0.5 * (x[skeletons.BODY25B.index("LHip")] + x[skeletons.BODY25B.index("RHip")]),
    )
    assert skeletons.get("BODY_25B") is skeletons.BODY25B


# ------------------------------------------------------------------------------------------------
# OpenSim's own reader as the reference for what write_trc writes
# ------------------------------------------------------------------------------------------------

def _opensim_table(path):
    """``(times, labels, xyz (frames, M, 3), metadata)`` as OpenSim's TRCFileAdapter reads ``path``."""
    opensim = import_opensim()
    t = opensim.TimeSeriesTableVec3(str(path))
    xyz = np.array([[[t.getRowAtIndex(r)[c].get(i) for i in range(3)] for c in range(t.getNumColumns())]
                    for r in range(t.getNumRows())])
    meta = {k: t.getTableMetaDataAsString(k) for k in t.getTableMetaDataKeys() if k != "header"}
    return np.asarray(t.getIndependentColumn()), tuple(t.getColumnLabels()), xyz, meta


def test_write_trc_is_read_by_opensim_with_missing_markers(tmp_path):
    """Missing markers anywhere in a row, also the last one (OpenSim 4 rejects a row ending in empty
    cells), Y-up and mm: OpenSim's TimeSeriesTableVec3, MarkersReference (its IK tool's input) and
    MarkerData read exactly what was meant."""
    opensim = import_opensim()
    rng = np.random.default_rng(4)
    names = ["Head", "RAnkle", "LAnkle"]
    p = rng.normal(size=(6, 3, 3))
    p[1, 1] = np.nan  # a middle marker missing
    p[4, 2] = np.nan  # the last marker missing
    p[5] = np.nan  # a whole frame missing
    path = trc.write_trc(tmp_path / "m.trc", names, p, 50.0, up="y", units="mm", start_frame=3)
    times, labels, xyz, meta = _opensim_table(path)
    assert labels == tuple(names)
    np.testing.assert_allclose(times, np.arange(3, 9) / 50.0, rtol=1e-12)
    expected_mm = 1000.0 * p[..., [1, 2, 0]]  # Pose2Sim's documented TRC (x, y, z) = world (y, z, x)
    np.testing.assert_allclose(xyz, expected_mm, rtol=1e-12, equal_nan=True)
    assert float(meta["DataRate"]) == 50.0 and meta["Units"] == "mm"
    assert int(meta["NumFrames"]) == 6 and int(meta["NumMarkers"]) == 3 and int(meta["OrigDataStartFrame"]) == 3
    ik_markers = opensim.MarkersReference(str(path), opensim.SetMarkerWeights())  # what OpenSim's IK reads
    ik_names = ik_markers.getNames()
    assert ik_markers.getNumFrames() == 6 and [ik_names.getElt(i) for i in range(ik_names.size())] == names
    md = opensim.MarkerData(str(path))
    assert md.getNumFrames() == 6 and md.getDataRate() == 50.0 and md.getUnits().getAbbreviation() == "mm"
    assert md.getFrame(0).getFrameTime() == pytest.approx(3 / 50.0)
    assert md.getFrame(2).getMarker(1).get(1) == pytest.approx(expected_mm[2, 1, 1], rel=1e-12)


def test_read_trc_agrees_with_opensim_on_real_files(shared_data):
    """Our reader against OpenSim's on the real Pose2Sim (pose-3d) and OpenCap (walk.trc) TRCs."""
    for rel in (P2S_TRC, "opencap_walk/walk.trc"):
        path = require(shared_data / rel)
        ours = trc.read_trc(path)
        times, labels, xyz, meta = _opensim_table(path)
        assert ours.names == labels and ours.units == meta["Units"] and ours.rate_hz == float(meta["DataRate"])
        np.testing.assert_allclose(ours.time_s, times, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.xyz, xyz, rtol=1e-12, equal_nan=True)


# ------------------------------------------------------------------------------------------------
# keypoint sets against the detectors' own definitions
# ------------------------------------------------------------------------------------------------

# mmpose configs/_base_/datasets/halpe26.py (RTMPose body26): keypoint_info names in id order; each
# left_/right_ name's 'swap' is its twin.
MMPOSE_HALPE26 = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
    "right_knee", "left_ankle", "right_ankle", "head", "neck", "hip", "left_big_toe", "right_big_toe",
    "left_small_toe", "right_small_toe", "left_heel", "right_heel",
)  # fmt: skip
# OpenPose src/openpose/pose/poseParameters.cpp, POSE_BODY_25B_BODY_PARTS.
OPENPOSE_BODY25B = (
    "Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist",
    "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "UpperNeck", "HeadTop", "LBigToe",
    "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
)  # fmt: skip
# Pose2Sim's names for the few keypoints it renames.
_P2S = {"UpperNeck": "Neck", "HeadTop": "Head", "head": "Head", "neck": "Neck", "hip": "Hip", "nose": "Nose"}


def _pose2sim_name(doc_name: str) -> str:
    if doc_name in _P2S:
        return _P2S[doc_name]
    for side, letter in (("left_", "L"), ("right_", "R")):
        if doc_name.startswith(side):
            return letter + "".join(w.capitalize() for w in doc_name[len(side):].split("_"))
    return doc_name


def test_keypoint_sets_match_mmpose_and_openpose_definitions():
    assert skeletons.HALPE26.names == tuple(_pose2sim_name(n) for n in MMPOSE_HALPE26)
    assert skeletons.COCO17.names == tuple(_pose2sim_name(n) for n in MMPOSE_HALPE26[:17])  # COCO = Halpe[:17]
    assert skeletons.BODY25B.names == tuple(_pose2sim_name(n) for n in OPENPOSE_BODY25B)
    for s, doc in ((skeletons.HALPE26, MMPOSE_HALPE26), (skeletons.COCO17, MMPOSE_HALPE26[:17])):
        swap = {i: doc.index(n.replace("left_", "right_") if n.startswith("left_") else n.replace("right_", "left_"))
                for i, n in enumerate(doc) if n.startswith(("left_", "right_"))}
        expected = {(i, j) for i, j in swap.items() if doc[i].startswith("left_")}
        assert set(s.lr_pairs) == expected
        np.testing.assert_array_equal(s.flip_permutation, [swap.get(i, i) for i in range(s.size)])
    assert len(skeletons.BODY25B.lr_pairs) == 11  # eyes, ears, shoulders ... heels
    # index maps: every common (Halpe-26) keypoint BODY_25B has, by the detectors' own indices
    m = skeletons.index_map(skeletons.BODY25B)
    assert m[MMPOSE_HALPE26.index("neck")] == OPENPOSE_BODY25B.index("UpperNeck")
    assert m[MMPOSE_HALPE26.index("head")] == OPENPOSE_BODY25B.index("HeadTop")
    assert m[MMPOSE_HALPE26.index("right_heel")] == OPENPOSE_BODY25B.index("RHeel")
    assert m[MMPOSE_HALPE26.index("hip")] == -1  # synthesised by to_set
    assert (skeletons.index_map(skeletons.COCO17) == np.r_[np.arange(17), -np.ones(9, int)]).all()


def test_trc_order_is_pose2sim_tree_pre_order():
    """Pose2Sim writes the markers of its skeleton trees (skeletons.py) in pre-order; BODY_25B's
    order is also checked against the real demo TRC in test_read_pose2sim_trc_and_axes."""
    legs = ("RHip", "RKnee", "RAnkle", "RBigToe", "RSmallToe", "RHeel", "LHip", "LKnee", "LAnkle", "LBigToe",
            "LSmallToe", "LHeel")
    arms = ("RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist")
    assert skeletons.HALPE26.trc_order == ("Hip",) + legs + ("Neck", "Head", "Nose") + arms
    assert skeletons.BODY25B.trc_order == legs + ("Neck", "Head", "Nose") + arms
    assert skeletons.COCO17.trc_order == ("RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "Nose") + arms
