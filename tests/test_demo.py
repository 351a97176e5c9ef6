"""`humar demo` end to end on a short scene: every stage runs, and each stage's error against the
synthetic ground truth is within what its own tests and the physics of the rig allow."""

from __future__ import annotations

import json

import numpy as np
import pytest

from humar_jax import cli
from humar_jax.io.mot import read_mot
from humar_jax.io.trc import read_trc_world


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory, augmenter_weights):
    out = tmp_path_factory.mktemp("demo")
    assert cli.main(["demo", "--out", str(out), "--duration-s", "12", "--rate-hz", "10", "--no-install"]) == 0
    return out


def test_demo_writes_its_files_and_metrics(demo_out):
    m = json.loads((demo_out / "demo_metrics.json").read_text())
    n = m["frames"]
    assert n == 120
    trc, p, _ = read_trc_world(demo_out / "keypoints_3d.trc")
    assert p.shape == (n, 26, 3) and trc.rate_hz == 10
    _, p_all, _ = read_trc_world(demo_out / "markers_augmented.trc")
    assert p_all.shape == (n, 26 + 43, 3)
    np.testing.assert_allclose(p_all[:, :26], p, equal_nan=True)
    columns, data, in_degrees = read_mot(demo_out / "angles.mot")
    assert in_degrees and data.shape == (n, 29) and columns[0] == "time"
    assert (demo_out / "demo.png").stat().st_size > 50_000


def test_demo_stage_errors_are_physical(demo_out):
    m = json.loads((demo_out / "demo_metrics.json").read_text())
    tri = m["triangulation"]
    # a 30 cm baseline at ~3 m with a few px of detector noise: centimetres, never metres
    assert tri["valid_fraction"] > 0.9
    assert 5.0 < tri["median_mm"] < 100.0 and tri["p95_mm"] < 400.0
    # IK alone, on the true markers of the true model, recovers the true angles
    assert m["ik_on_true_markers_joint_angle_rmse_deg_mean"] < 0.5
    # the whole chain stays within tens of degrees (noise-free it would be the row above)
    assert m["ik_joint_angle_rmse_deg_mean"] < 30.0
    assert m["ik_marker_rms"]["median_mm"] < 60.0
