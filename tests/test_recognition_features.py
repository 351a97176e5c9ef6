"""Viewpoint-invariant recogniser inputs (humar_jax.recognition.features) against closed forms
(SciPy rotations, rigid-body distances), the joint fit's rotation equivariance on a real MSR Action3D
clip, and the trainer's augmentations (which frames a window reads)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import require

from humar_jax.recognition import features as F


def _roots(T=40, seed=0):
    rng = np.random.default_rng(seed)
    root = np.zeros((T, 6))
    root[:, :3] = rng.normal(size=(T, 3))
    root[:, 3:] = np.cumsum(rng.normal(0, 0.05, (T, 3)), axis=0) + [0.1, -0.2, 1.0]
    return root, np.arange(T) / 15.0


def test_relative_pelvis_ignores_any_rigid_motion_of_the_scene():
    root, t = _roots()
    rel = F.relative_pelvis(root, t)
    R = Rotation.from_euler("ZXY", root[:, 3:]).as_matrix()
    for G in Rotation.from_euler("zyx", [[90, 0, 0], [170, 25, -10], [0, 30, 0]], degrees=True).as_matrix():
        moved = root.copy()
        moved[:, 3:] = Rotation.from_matrix(G @ R).as_euler("ZXY")
        np.testing.assert_allclose(F.relative_pelvis(moved, t), rel, atol=1e-9)
    # the reference is the chordal mean of the first 1.5 s: those frames are near identity on average
    ref = t < F.REFERENCE_S
    mean = Rotation.from_euler("ZXY", rel[ref]).as_matrix().mean(axis=0)
    U, _, Vt = np.linalg.svd(mean)
    np.testing.assert_allclose(U @ Vt, np.eye(3), atol=1e-9)
    # a constant orientation reads as zero; lost frames stay NaN and are not in the reference
    const = np.tile(root[:1], (10, 1))
    const[3] = np.nan
    out = F.relative_pelvis(const, np.arange(10) / 15.0)
    assert np.isnan(out[3]).all() and np.allclose(np.delete(out, 3, axis=0), 0, atol=1e-9)


def test_standard_pose_is_the_standard_body_posed_by_the_angles():
    from humar_jax.body.fk import forward_kinematics_batch
    from humar_jax.body.model import default_model

    rng = np.random.default_rng(1)
    T = 30
    q = rng.uniform(-0.6, 0.6, (T, 22)).astype(np.float32)
    rel = rng.uniform(-0.5, 0.5, (T, 3)).astype(np.float32)
    q[5] = np.nan
    kp = F.standard_pose(q, rel).reshape(T, 26, 3)
    assert np.isnan(kp[5]).all() and np.isfinite(np.delete(kp, 5, axis=0)).all()
    # the pelvis orientation alone rotates the zero-angle body rigidly about the origin
    zero = F.standard_pose(np.zeros((2, 22), np.float32), np.array([[0, 0, 0], rel[0]], np.float32)).reshape(2, 26, 3)
    C = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])  # Y-up ground -> Z-up world
    Rw = C @ Rotation.from_euler("ZXY", rel[0]).as_matrix() @ C.T
    np.testing.assert_allclose(zero[1], zero[0] @ Rw.T, atol=2e-6)
    # the same as posing the default model directly
    root = np.zeros((T, 6), np.float32)
    root[:, 3:] = rel
    ref = np.asarray(forward_kinematics_batch(default_model(), np.nan_to_num(root), np.nan_to_num(q)).keypoints_world_m)
    np.testing.assert_allclose(np.delete(kp, 5, axis=0), np.delete(ref, 5, axis=0), atol=1e-6)


def test_input_kinds_listed_once():
    from humar_jax.commands.train import INPUT_KINDS as cli
    from humar_jax.recognition.data import INPUT_KINDS

    assert cli == INPUT_KINDS


def test_joint_fit_is_rotation_equivariant_on_a_real_clip(shared_data):
    from humar_jax.ik.joints import fit_joints, solve_joint_streams
    from humar_jax.io.skeleton_import import ImportOptions, import_skeletons
    from humar_jax.pipeline.skeleton_derived import default_config
    from humar_jax.recognition.data import skeleton_spec, frame_features

    src = require(shared_data / "msr_action3d" / "real_world_coordinates")
    imp = import_skeletons(ImportOptions("msr-action3d", src, clips="a05_s02_e01"))
    tr = imp.trials[0].arrays()
    names = imp.fields["skeleton"]
    from humar_jax.skeletons import SKELETONS

    names = SKELETONS[names].names
    joints = tr["joints_m"].astype(np.float64)
    cfg = default_config()
    fit = fit_joints(joints, names, tr["time_s"], cfg)
    c = np.nanmean(joints.reshape(-1, 3), axis=0)
    Gs = [Rotation.from_euler(a, d, degrees=True).as_matrix() for a, d in (("z", 0), ("z", 120), ("x", 30))]
    fits = solve_joint_streams(fit.model, np.stack([(joints - c) @ G.T + c for G in Gs]), names, cfg)
    d0 = np.abs(fits[0].q_rad - fit.q_rad)  # the identity: the fit itself, to float rounding (vmapped vs one)
    assert np.median(d0) < 1e-4 and np.mean(d0 < 1e-2) > 0.97
    group = skeleton_spec(dict(label_groups=[g.to_json() for g in imp.fields["label_groups"]])).groups[0]
    x0 = frame_features(tr, dict(ik_q_rad=fit.q_rad, ik_root=fit.root), "angles", group)
    for f in fits[1:]:
        # float rounding, amplified along the fit's flat directions (a straight arm's rotation): > 97 %
        # of angles within 1 deg on an Intel Xeon, 96.0 % on an AMD EPYC (same code, same data)
        d = np.degrees(np.abs(f.q_rad - fit.q_rad))
        assert np.median(d) < 0.05 and np.mean(d < 1.0) > 0.94, (np.median(d), np.mean(d < 1.0))
        x = frame_features(tr, dict(ik_q_rad=f.q_rad, ik_root=f.root), "angles", group)
        assert x.shape == x0.shape == (len(joints), 23)
        # the relative pelvis channels do not see the rotation
        assert np.median(np.degrees(np.abs(x[:, -3:] - x0[:, -3:]))) < 0.05
        moved = np.degrees(np.abs(f.root[:, 3:] - fit.root[:, 3:])).max(axis=1)
        assert np.mean(moved > 10) > 0.9  # the raw root does


@pytest.fixture(scope="module")
def frames():
    from humar_jax.recognition.data import build_frames

    # feature = (trial id, frame index within the trial); labels = frame index
    trials = [(f"t{i}", np.stack([np.full(T, i), np.arange(T)], 1).astype(np.float32), np.arange(T, dtype=np.int32))
              for i, T in enumerate((30, 7, 50))]
    return build_frames(trials, window=10)


def test_time_scale_reads_only_the_windows_own_trial_ending_at_its_frame(frames):
    import jax

    from humar_jax.recognition.train import _augmented, trial_starts

    first = trial_starts(frames)
    for i, name in enumerate(frames.names):  # every frame maps to its own trial's first real frame
        real = frames.ends[frames.trial_of == i]
        assert (first[real] == real[0]).all() and (first[real[0] - 9:real[0]] == real[0]).all()
    ends = frames.ends
    xb, yb, vb = _augmented(frames.x, frames.y, frames.valid, first, ends, jax.random.key(0), 10, 0.5, 0.0)
    xb, yb, vb = map(np.asarray, (xb, yb, vb))
    trial = frames.trial_of
    np.testing.assert_array_equal(xb[:, -1], frames.x[ends])  # the window ends at its own frame
    assert (xb[vb][:, 0] == np.repeat(trial, vb.sum(1))).all()  # no frame of another trial is read as valid
    assert (yb[vb] == xb[vb][:, 1]).all()  # labels read alongside
    steps = np.diff(xb[..., 1], axis=1)[vb[:, 1:] & vb[:, :-1]]
    assert steps.min() >= 0 and steps.max() <= 2  # speeds within [1/1.5, 1.5], rounded
    assert 0 in steps and 2 in steps  # some windows slowed, some sped up
    # no augmentation: the plain windows
    xb0, _, vb0 = _augmented(frames.x, frames.y, frames.valid, first, ends, jax.random.key(0), 10, 0.0, 0.0)
    from humar_jax.recognition.data import window_index

    np.testing.assert_array_equal(np.asarray(xb0), frames.x[window_index(ends, 10)])
    xn, _, _ = _augmented(frames.x, frames.y, frames.valid, first, ends, jax.random.key(1), 10, 0.0, 0.5)
    noise = np.asarray(xn) - np.asarray(xb0)
    assert abs(noise.std() - 0.5) < 0.02 and abs(noise.mean()) < 0.02
