"""HUMAR-S motion: grammar, balance, timing, feet on the ground, chair height, limits, gait realism.

Ground-truth checks go through FK of the subject's generator body (synth/genbody.py: not the
fitting model, whose FK must *not* reproduce the data) on the stored root and joint angles, and
against real data (OpenCap walk.mot) where it exists.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from humar_jax.body import topology as topo
from humar_jax.body.fk import forward_kinematics_batch
from humar_jax.body.model import default_model
from humar_jax.synth import actions as A
from humar_jax.synth import genbody as GB
from humar_jax.synth import sessions as S
from humar_jax.synth.render import RenderConfig, render_trial
from humar_jax.synth.trajectory import FOOT_POINTS, leg_geometry

CFG = S.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=150.0, rate_hz=20.0)


@pytest.fixture(scope="module")
def trial():
    """One 150 s trial at 20 Hz, with a cue deck forcing sitting, squatting and walking."""
    subj = S.sample_subjects(CFG, 3)[0]
    cues = np.array([A.WALKING, A.TWO_ARMS_PICKING, A.SITTING, A.COME_TWO_ARMS, A.SQUATTING, A.STANDING,
                     A.BACKGROUND, A.WALKING, A.STOP_SIGN, A.SITTING, A.RIGHT_ARM_PICKING, A.STANDING, A.TWO_THUMBS_UP])  # fmt: skip
    out = render_trial(CFG, RenderConfig(), subj, 0, cues, seed=3)
    body, _ = GB.subject_body(subj, GB.default_config(), seed=3)
    fk = GB.generator_fk_batch(body, jnp.asarray(out["root"]), jnp.asarray(out["q_rad"]))
    return subj, body.skeleton, out, fk


def test_stored_ground_truth_is_the_generator_body_not_the_fitting_model(trial):
    subj, _, out, fk = trial
    np.testing.assert_allclose(np.asarray(fk.keypoints_world_m), out["keypoints_world_m"], atol=2e-5)
    np.testing.assert_allclose(np.asarray(fk.markers_world_m), out["markers_world_m"], atol=2e-5)
    # no inverse crime: the fitting model's FK at the true angles misses the stored markers by
    # centimetres (segment lengths, joint centres, palpation, STA, trunk and shoulder girdle)
    model = default_model(subj.height_m, subj.mass_kg)
    fit = forward_kinematics_batch(model, jnp.asarray(out["root"]), jnp.asarray(out["q_rad"]))
    d_mk = np.linalg.norm(np.asarray(fit.markers_world_m) - out["markers_world_m"], axis=-1)
    d_jc = np.linalg.norm(np.asarray(fit.joint_centres_world_m) - out["joint_centres_world_m"], axis=-1)
    assert 0.005 < np.median(d_mk) < 0.08 and 0.005 < np.median(d_jc) < 0.08


def test_feet_touch_the_ground_without_penetration(trial):
    _, _, out, fk = trial
    kp = np.asarray(fk.keypoints_world_m, np.float64)
    mk = np.asarray(fk.markers_world_m, np.float64)
    lowest = np.minimum(kp[:, np.r_[FOOT_POINTS["r"], FOOT_POINTS["l"]], 2].min(1), 1e9)
    assert np.max(np.abs(lowest)) < 1e-3  # every frame: lowest foot point on z = 0 (+-1 mm)
    assert mk[..., 2].min() > -5e-3 and kp[..., 2].min() > -1e-3  # nothing sinks into the floor


def test_stance_foot_barely_slides(trial):
    _, _, out, fk = trial
    kp = np.asarray(fk.keypoints_world_m, np.float64)
    rate = CFG.rate_hz
    speeds = []
    for s in "rl":
        fp = kp[:, FOOT_POINTS[s]]
        low, idx = fp[..., 2].min(1), fp[..., 2].argmin(1)
        contact = (low[1:] < 0.005) & (low[:-1] < 0.005)
        n = len(fp)  # the same material point (this frame's lowest) in both frames
        step = fp[np.arange(1, n), idx[1:], :2] - fp[np.arange(n - 1), idx[1:], :2]
        speeds.append((np.linalg.norm(step, axis=1) * rate)[contact])
    sp = np.concatenate(speeds)
    assert np.median(sp) < 0.03 and np.percentile(sp, 90) < 0.15  # m/s; gait speed is ~1 m/s


def test_walking_translates_and_turns_inside_the_area(trial):
    _, _, out, _ = trial
    walk = out["lower_label"] == A.WALKING
    xy = out["root"][:, [2, 0]]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) * CFG.rate_hz
    assert 0.5 < np.median(speed[walk[1:]]) < 1.5
    assert np.median(speed[(out["lower_label"] == A.SITTING)[1:]]) < 0.05
    heading = np.unwrap(out["root"][walk, 5])
    assert np.ptp(heading) > np.pi / 2  # turns
    assert xy[:, 0].min() > -1.6 and xy[:, 0].max() < 1.6 and xy[:, 1].min() > -1.3 and xy[:, 1].max() < 0.8


def test_sitting_pelvis_height_matches_chair_and_feet_stay_flat(trial):
    _, model, out, fk = trial
    legs = leg_geometry(model)
    jc = np.asarray(fk.joint_centres_world_m, np.float64)
    sit = out["lower_label"] == A.SITTING
    assert sit.sum() > 20
    hip_z = 0.5 * (jc[sit, topo.JOINT_NAMES.index("hip_r"), 2] + jc[sit, topo.JOINT_NAMES.index("hip_l"), 2])
    assert abs(np.median(hip_z) - (float(out["chair_height_m"]) + legs.hip_above_seat_m)) < 0.02
    # feet flat: heel-to-toe height difference as in the neutral standing pose
    kp = np.asarray(fk.keypoints_world_m, np.float64)
    neutral = forward_kinematics_batch(model, jnp.zeros((1, 6)), jnp.zeros((1, 22)))
    kp0 = np.asarray(neutral.keypoints_world_m[0], np.float64)
    h, t = FOOT_POINTS["r"][0], FOOT_POINTS["r"][1]
    d0 = kp0[t, 2] - kp0[h, 2]
    for lab in (A.SITTING, A.SQUATTING, A.STANDING):
        sel = out["lower_label"] == lab
        assert np.median(np.abs(kp[sel, t, 2] - kp[sel, h, 2] - d0)) < 0.02, lab
    # squatting is lower than sitting, standing highest
    z = 0.5 * (jc[:, topo.JOINT_NAMES.index("hip_r"), 2] + jc[:, topo.JOINT_NAMES.index("hip_l"), 2])
    zs = {lab: np.median(z[out["lower_label"] == lab]) for lab in (A.STANDING, A.SITTING, A.SQUATTING)}
    assert zs[A.SQUATTING] < zs[A.SITTING] < zs[A.STANDING] - 0.3


def test_joint_angles_stay_within_model_limits(trial):
    _, model, out, _ = trial
    lim = np.asarray(model.q_limits_rad)
    assert np.all(out["q_rad"] >= lim[:, 0] - 1e-6) and np.all(out["q_rad"] <= lim[:, 1] + 1e-6)


def test_grammar_transitions_and_reaction_delay(trial):
    _, _, out, _ = trial
    low = out["lower_label"]
    change = np.flatnonzero(np.diff(low)) + 1
    allowed_before = {A.SITTING: {A.SITTING_DOWN}, A.SQUATTING: {A.SQUATTING_DOWN},
                      A.STANDING_UP: {A.SITTING, A.SQUATTING}, A.SITTING_DOWN: {A.STANDING, A.WALKING, A.STANDING_UP},
                      A.SQUATTING_DOWN: {A.STANDING, A.WALKING, A.STANDING_UP}}  # fmt: skip
    for i in change:
        if low[i] in allowed_before:
            assert low[i - 1] in allowed_before[low[i]], (low[i - 1], low[i])
    # transitory labels are short, motions long
    for lab, (lo, hi) in {A.SITTING_DOWN: (1.0, 3.0), A.STANDING_UP: (1.0, 3.0), A.SQUATTING_DOWN: (0.9, 2.8)}.items():
        runs = _runs(low == lab) / CFG.rate_hz
        assert runs.size and np.all((runs >= lo) & (runs <= hi)), (lab, runs)
    # every upper-label change follows a cue by a reaction delay < 1 s
    up = out["upper_label"]
    t = out["time_s"]
    for i in np.flatnonzero(np.diff(up)) + 1:
        dt = t[i] - out["cue_times_s"]
        assert np.any((dt > 0.1) & (dt < 1.0))
    gaps = np.diff(out["cue_times_s"])
    assert np.all((gaps >= 5.0) & (gaps <= 15.0))
    # every cue is obeyed: the cued label is performed soon after it (a seat from a squat needs
    # standing up + sitting down, ~4.5 s; everything else one reaction delay + one transition)
    for ct, cl in zip(out["cue_times_s"], out["cue_labels"]):
        stream = low if cl in A.LOWER_COMMANDS else up
        done = np.flatnonzero((t >= ct) & (stream == cl))
        assert done.size and t[done[0]] - ct < 6.0, (ct, cl)
        assert t[done[0]] - ct > 0.1  # never before the reaction delay


def _runs(mask):
    d = np.diff(np.r_[0, mask.astype(int), 0])
    return np.flatnonzero(d == -1) - np.flatnonzero(d == 1)


def test_cue_deck_balances_labels_over_the_paper_sized_dataset():
    cfg = S.SessionConfig()
    deck = S.deal_cue_kinds(cfg, seed=5)
    kinds, counts = np.unique(deck, return_counts=True)
    assert set(kinds) == set(A.LOWER_COMMANDS + A.UPPER_LABELS)
    assert counts.max() - counts.min() <= 1
    assert 15 <= deck.shape[2] <= 20  # ~20 actions per 3-minute trial at 5-15 s cue intervals
    subjects = S.sample_subjects(cfg, seed=5)
    h = np.array([s.height_m for s in subjects])
    m = np.array([s.mass_kg for s in subjects])
    assert abs(h.mean() - 1.72) < 1e-6 and abs(h.std() - 0.09) < 1e-6
    assert abs(m.mean() - 70.21) < 1e-6 and abs(m.std() - 15.88) < 1e-6
    assert sum(s.sex == "F" for s in subjects) == 3


def test_gait_curves_match_real_opencap_walking(shared_data):
    """The normative gait (amplitude 1) has the hip and knee ranges of a real OpenSim IK walk."""
    from conftest import require

    from humar_jax.body.dofs import dof_index
    from humar_jax.synth.motions import gait_pose

    path = require(shared_data / "opencap_walk" / "walk.mot")
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.strip() == "endheader")
    cols = lines[i + 1].split("\t")
    d = np.loadtxt(lines[i + 2:])
    q, _ = gait_pose(np.linspace(0, 3, 600), 1.0, 1.0)
    for ours, theirs, tol in (("hip_flexion_r", "hip_flexion_r", 12.0), ("knee_flexion_r", "knee_angle_r", 8.0)):
        rom_ours = np.ptp(q[:, dof_index(ours)])
        x = d[:, cols.index(theirs)]
        rom_real = np.percentile(x, 98) - np.percentile(x, 2)
        assert abs(rom_ours - rom_real) < tol, (ours, rom_ours, rom_real)
        assert abs(np.max(q[:, dof_index(ours)]) - np.percentile(x, 98)) < tol


def test_confusable_trio_is_close_in_joint_space(trial):
    """Two thumbs up, come sign two arms and stop sign differ by less than they differ from picking."""
    _, _, out, _ = trial
    from humar_jax.body.dofs import dof_indices

    cols = dof_indices(("shoulder_flexion_r", "elbow_flexion_r", "shoulder_flexion_l", "elbow_flexion_l"))
    q = np.rad2deg(out["q_rad"][:, cols])
    mean = {lab: q[out["upper_label"] == lab].mean(0) for lab in (A.TWO_THUMBS_UP, A.COME_TWO_ARMS, A.STOP_SIGN, A.TWO_ARMS_PICKING)}
    trio = (A.TWO_THUMBS_UP, A.COME_TWO_ARMS, A.STOP_SIGN)
    within = max(np.linalg.norm(mean[a] - mean[b]) for a in trio for b in trio)
    assert within < 80.0
    # shoulders raised in front for all three (the ambiguity the paper reports)
    for lab in trio:
        assert 20.0 < mean[lab][0] < 70.0 and 20.0 < mean[lab][2] < 70.0


def test_every_frame_has_one_lower_and_one_upper_label(trial):
    _, _, out, _ = trial
    T = out["time_s"].size
    assert out["lower_label"].shape == (T,) and out["upper_label"].shape == (T,)
    assert np.all((out["lower_label"] >= 1) & (out["lower_label"] <= 7))
    assert np.all((out["upper_label"] >= 8) & (out["upper_label"] <= 17))
    bg = out["upper_label"] == A.BACKGROUND  # the background variant is set exactly while label 17
    assert np.all((out["background_variant"] >= 0) == bg)


def test_subject_faces_the_rig_and_stays_at_the_paper_distance(trial):
    """Facing measured on the FK keypoints (hip line), not on the stored heading, vs the rig centre."""
    from humar_jax.camera.model import default_stereo_rig

    _, _, out, fk = trial
    kp = np.asarray(fk.keypoints_world_m, np.float64)
    from humar_jax.skeletons import HALPE26

    names = list(HALPE26.names)
    right = kp[:, names.index("RHip")] - kp[:, names.index("LHip")]
    fwd = np.cross([0.0, 0.0, 1.0], right)[:, :2]  # neutral: right = +X -> forward = +Y
    rig_c = np.asarray(default_stereo_rig().camera_centres_world_m(), np.float64).mean(0)
    pelvis = 0.5 * (kp[:, names.index("RHip")] + kp[:, names.index("LHip")])
    to_rig = rig_c[:2] - pelvis[:, :2]
    ang = np.degrees(np.arctan2(fwd[:, 0] * to_rig[:, 1] - fwd[:, 1] * to_rig[:, 0], np.einsum("ti,ti->t", fwd, to_rig)))
    still = out["lower_label"] != A.WALKING
    assert np.mean(np.abs(ang[still]) <= 30.0) > 0.97 and np.median(np.abs(ang[still])) < 20.0
    dist = np.linalg.norm(to_rig, axis=1)
    assert np.mean((dist >= 2.5) & (dist <= 4.0)) > 0.95 and dist.min() > 2.0
