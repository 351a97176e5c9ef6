"""TRC I/O and keypoint sets, against the real Pose2Sim and OpenCap files."""

from __future__ import annotations

import numpy as np
import pytest

from humar_jax import skeletons
from humar_jax.data import trc
from humar_jax.errors import InputFileError

from conftest import require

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
