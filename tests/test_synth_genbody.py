"""The generator body of HUMAR-S (synth/genbody.py) differs from the fitting model as documented.

References: NumPy float64 neutral-pose geometry (offsets summed along the chain), the Harrington
(2007) regression applied to the generator's own pelvis markers, closed-form rotations, the
documented SDs (sampling error stated per check), and IK on the generator's true markers.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from humar_jax.body import topology as topo
from humar_jax.body.anthropometry import harrington_hjc_m
from humar_jax.body.dofs import DOF_NAMES, dof_index
from humar_jax.body.fk import forward_kinematics_batch
from humar_jax.body.model import default_model
from humar_jax.synth import genbody as GB

SEG = topo.SEG
N_BODIES = 400


def _neutral_points(model):
    """NumPy float64: every segment origin, marker and joint centre in the neutral pose (all
    rotations identity, so positions are sums of offsets along the chain; OpenSim ground axes)."""
    off = np.asarray(model.joint_offset_m, np.float64)
    org = np.zeros((topo.NUM_SEGMENTS, 3))
    for s in range(1, topo.NUM_SEGMENTS):
        org[s] = org[topo.SEGMENT_PARENTS[s]] + off[s]
    mk = org[topo.MARKER_SEGMENT] + np.asarray(model.marker_local_m, np.float64)
    return org, mk


@pytest.fixture(scope="module")
def bodies():
    rng = np.random.default_rng(2026)
    return [GB.sample_body(1.72, 70.0, GB.default_config(), rng)[0] for _ in range(N_BODIES)]


def test_exact_config_reproduces_the_fitting_model():
    body, _ = GB.sample_body(1.72, 70.0, GB.exact_config(), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    q = jnp.asarray(np.deg2rad(rng.uniform(-50, 50, (64, 22))), jnp.float32)
    root = jnp.asarray(np.c_[rng.normal(0, 1, (64, 3)), rng.uniform(-1, 1, (64, 3))], jnp.float32)
    a = GB.generator_fk_batch(body, root, q)
    b = forward_kinematics_batch(default_model(1.72, 70.0), root, q)
    for k in ("markers_world_m", "keypoints_world_m", "joint_centres_world_m", "p_world_segment_m"):
        np.testing.assert_allclose(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)), atol=1e-5, err_msg=k)


def test_segment_lengths_spread_as_documented(bodies):
    """Hip-knee, knee-ankle, shoulder-elbow, elbow-wrist distances vs de Leva's: the relative SD is
    sqrt(sd^2 + asym^2 + (centre SDs / L)^2) (the joint-centre offsets change lengths too)."""
    cfg = GB.default_config()
    ref_org, _ = _neutral_points(default_model(1.72, 70.0))
    pairs = {"thigh": ("femur", "tibia", cfg.hjc_sd_m, cfg.joint_centre_sd_m),
             "shank": ("tibia", "foot", cfg.joint_centre_sd_m, cfg.joint_centre_sd_m),
             "upper_arm": ("humerus", "forearm", cfg.joint_centre_sd_m, cfg.joint_centre_sd_m)}  # fmt: skip
    for name, (prox, dist, sd_p, sd_d) in pairs.items():
        ratios = []
        for b in bodies:
            org, _ = _neutral_points(b.skeleton)
            for s in "rl":
                L = np.linalg.norm(org[SEG[f"{dist}_{s}"]] - org[SEG[f"{prox}_{s}"]])
                L0 = np.linalg.norm(ref_org[SEG[f"{dist}_{s}"]] - ref_org[SEG[f"{prox}_{s}"]])
                ratios.append(np.log(L / L0))
        L0 = np.linalg.norm(ref_org[SEG[f"{dist}_r"]] - ref_org[SEG[f"{prox}_r"]])
        expected = np.sqrt(cfg.segment_length_sd**2 + cfg.segment_asymmetry_sd**2 + (sd_p**2 + sd_d**2) / L0**2)
        # 400 subjects (sides correlated): SE of the SD ~ 3.5 %; 15 % is > 4 SE
        assert abs(np.std(ratios) / expected - 1) < 0.15, (name, np.std(ratios), expected)
        assert abs(np.mean(ratios)) < 0.01, name


def test_joint_centres_miss_the_marker_based_estimates_by_the_documented_amounts(bodies):
    """Knee centre vs mid-epicondyles, ankle vs mid-malleoli: per-axis SD sqrt(sd_jc^2 + sd_palp^2 / 2).
    HJC vs Harrington on the generator's own (misplaced) pelvis markers: 1-2 cm 3D RMS."""
    cfg = GB.default_config()
    pred = np.sqrt(cfg.joint_centre_sd_m**2 + cfg.palpation_sd_m**2 / 2)
    errs = {"knee": [], "ankle": []}
    hjc_err = []
    for b in bodies:
        org, mk = _neutral_points(b.skeleton)
        m = {n: mk[i] for i, n in enumerate(topo.MARKER_NAMES)}
        for s, S in (("r", "r"), ("l", "L")):
            errs["knee"].append(org[SEG[f"tibia_{s}"]] - 0.5 * (m[f"{S}_knee_study"] + m[f"{S}_mknee_study"]))
            errs["ankle"].append(org[SEG[f"foot_{s}"]] - 0.5 * (m[f"{S}_ankle_study"] + m[f"{S}_mankle_study"]))
        ra, la, rp, lp = m["r.ASIS_study"], m["L.ASIS_study"], m["r.PSIS_study"], m["L.PSIS_study"]
        o = 0.5 * (ra + la)
        z = (ra - la) / np.linalg.norm(ra - la)
        x = o - 0.5 * (rp + lp)
        x = x - z * (x @ z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        pw, pd = np.linalg.norm(ra - la), np.linalg.norm(o - 0.5 * (rp + lp))
        hjc = harrington_hjc_m(pw, pd)
        hjc_err.append(org[SEG["femur_r"]] - (o + R @ hjc))
        hjc_err.append(org[SEG["femur_l"]] - (o + R @ (hjc * [1, 1, -1])))
    for name, e in errs.items():
        sd = np.std(np.asarray(e), axis=0)  # 800 samples per axis: SE ~ 2.5 %
        np.testing.assert_allclose(sd, pred, rtol=0.12, err_msg=name)
    rms = np.sqrt(np.mean(np.sum(np.asarray(hjc_err) ** 2, axis=1)))
    assert 0.010 < rms < 0.020, rms


def test_palpation_error_is_per_marker_and_has_the_documented_sd():
    """Same seed with and without palpation error: the only difference is the placement error,
    N(0, palpation_sd_m) per axis; the virtual HJC markers are exact."""
    cfg = GB.default_config()
    diffs = []
    for seed in range(60):
        a, _ = GB.sample_body(1.72, 70.0, cfg, np.random.default_rng(seed))
        b, _ = GB.sample_body(1.72, 70.0, dataclasses.replace(cfg, palpation_sd_m=0.0), np.random.default_rng(seed))
        diffs.append(np.asarray(a.skeleton.marker_local_m, np.float64) - np.asarray(b.skeleton.marker_local_m, np.float64))
        np.testing.assert_array_equal(a.skeleton.joint_offset_m, b.skeleton.joint_offset_m)
    d = np.asarray(diffs)
    hjc = [topo.marker_index("RHJC_study"), topo.marker_index("LHJC_study")]
    assert np.all(d[:, hjc] == 0)
    rest = np.delete(d, hjc, axis=1).reshape(-1)  # 60 x 41 x 3 = 7380 draws: SE of the SD 0.8 %
    assert abs(np.std(rest) / cfg.palpation_sd_m - 1) < 0.04 and abs(np.mean(rest)) < 3e-4


def _poses(n, rng):
    q = np.zeros((n, 22))
    for name, lo, hi in (("hip_flexion", -10, 100), ("hip_adduction", -15, 15), ("hip_rotation", -20, 20),
                         ("knee_flexion", 0, 110), ("ankle_dorsiflexion", -20, 20), ("elbow_flexion", 10, 120),
                         ("forearm_pronation", 20, 150), ("shoulder_rotation", -30, 40)):  # fmt: skip
        for s in "rl":
            q[:, dof_index(f"{name}_{s}")] = np.deg2rad(rng.uniform(lo, hi, n))
    return q


def test_soft_tissue_artefact_is_bounded_and_linear_in_its_driving_angles():
    """Thigh and shank markers move in their bone frame by a linear function of the hip / knee /
    ankle angles (refit here by least squares on the geometry), capped at the table's bound, with
    the table's coefficient SDs; the elbow angle does not move them."""
    cfg = GB.default_config()
    rng = np.random.default_rng(5)
    q = _poses(300, rng)
    root = np.zeros((300, 6))
    groups = {"thigh": ("r_thigh1_study", "r_thigh2_study", "r_thigh3_study"), "sh": ("r_sh1_study", "r_sh2_study", "r_sh3_study")}
    drivers = [dof_index(n) for n in ("hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_flexion_r",
                                      "ankle_dorsiflexion_r", "elbow_flexion_r")]  # fmt: skip
    coefs = {g: [] for g in groups}
    for seed in range(25):
        a, _ = GB.sample_body(1.72, 70.0, cfg, np.random.default_rng(seed))
        b, _ = GB.sample_body(1.72, 70.0, dataclasses.replace(cfg, sta_scale=0.0), np.random.default_rng(seed))
        fa = GB.generator_fk_batch(a, jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32))
        fb = GB.generator_fk_batch(b, jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32))
        R = np.asarray(fb.R_world_segment, np.float64)
        for g, names in groups.items():
            for n in names:
                i = topo.marker_index(n)
                seg = topo.MARKER_SEGMENT[i]
                d_world = np.asarray(fa.markers_world_m[:, i], np.float64) - np.asarray(fb.markers_world_m[:, i], np.float64)
                d_loc = np.einsum("tji,tj->ti", R[:, seg], d_world)  # in the bone frame
                cap = GB.STA_TABLE[g][1]
                assert np.linalg.norm(d_loc, axis=1).max() < cap + 2e-5
                free = np.linalg.norm(d_loc, axis=1) < cap - 1e-4
                assert free.mean() > 0.5
                X = np.c_[q[free][:, drivers], np.ones(free.sum())]
                c, *_ = np.linalg.lstsq(X, d_loc[free], rcond=None)
                resid = d_loc[free] - X @ c
                assert np.sqrt(np.mean(resid**2)) < 5e-5 * (1 + np.abs(d_loc).max() / 0.01)  # linear to float32
                assert np.all(np.abs(c[5]) < 2e-4)  # elbow flexion does not drive a thigh/shank marker
                coefs[g].append(c[:5])
    for g, table_sd in (("thigh", {0: 0.006, 3: 0.006}), ("sh", {3: 0.004, 4: 0.003})):
        c = np.asarray(coefs[g])  # (75, 5, 3)
        for j, sd in table_sd.items():  # 225 draws: SE of the SD ~ 5 %
            assert abs(np.std(c[:, j]) / sd - 1) < 0.2, (g, j, np.std(c[:, j]), sd)


def test_two_segment_trunk_moves_the_upper_trunk_by_the_closed_form():
    """Only the trunk split on: at lumbar flexion theta, every upper-trunk point is displaced from
    the one-joint model's by |R(s theta) h - R(theta) h| = 2 |h| sin((1 - s) theta / 2)."""
    cfg = dataclasses.replace(GB.exact_config(), trunk_lower_share=(0.6, 0.25))
    body, _ = GB.sample_body(1.72, 70.0, cfg, np.random.default_rng(0))
    model = default_model(1.72, 70.0)
    theta = np.deg2rad(np.linspace(0, 70, 15))
    q = np.zeros((15, 22))
    q[:, dof_index("lumbar_flexion")] = theta
    root = jnp.zeros((15, 6))
    a = GB.generator_fk_batch(body, root, jnp.asarray(q, jnp.float32))
    b = forward_kinematics_batch(model, root, jnp.asarray(q, jnp.float32))
    mk = np.asarray(model.marker_local_m, np.float64)
    top = 0.5 * (mk[topo.marker_index("C7_study")] + 0.5 * (mk[topo.marker_index("r_shoulder_study")] + mk[topo.marker_index("L_shoulder_study")]))
    h = cfg.thoracolumbar_height_frac * np.linalg.norm(top)
    expected = 2 * h * np.sin((1 - 0.6) * theta / 2)
    c7 = topo.marker_index("C7_study")
    got = np.linalg.norm(np.asarray(a.markers_world_m[:, c7]) - np.asarray(b.markers_world_m[:, c7]), axis=-1)
    np.testing.assert_allclose(got, expected, atol=2e-6)
    hips = np.asarray(a.markers_world_m[:, topo.marker_index("r.ASIS_study")]) - np.asarray(b.markers_world_m[:, topo.marker_index("r.ASIS_study")])
    assert np.abs(hips).max() < 1e-6  # the pelvis does not move


def test_shoulder_girdle_moves_only_above_the_rhythm_onset():
    """Acromion relative to C7 is fixed below ``rhythm_onset_deg`` of humeral elevation and moves
    by the clavicle's rotation about the sternoclavicular joint above it (SciPy float64)."""
    d = GB.default_config()
    cfg = dataclasses.replace(GB.exact_config(), clavicle_elevation_gain=d.clavicle_elevation_gain,
                              clavicle_retraction_gain=d.clavicle_retraction_gain,
                              scapula_upward_gain=d.scapula_upward_gain)  # rhythm_sd 0: the mean gains
    body, _ = GB.sample_body(1.72, 70.0, cfg, np.random.default_rng(0))
    model = default_model(1.72, 70.0)
    elev = np.deg2rad(np.array([0.0, 10.0, 19.0, 40.0, 90.0, 150.0]))
    q = np.zeros((elev.size, 22))
    q[:, dof_index("shoulder_flexion_r")] = elev
    root = jnp.zeros((elev.size, 6))
    a = GB.generator_fk_batch(body, root, jnp.asarray(q, jnp.float32))
    b = forward_kinematics_batch(model, root, jnp.asarray(q, jnp.float32))
    acr = topo.marker_index("r_shoulder_study")
    got = np.linalg.norm(np.asarray(a.markers_world_m[:, acr]) - np.asarray(b.markers_world_m[:, acr]), axis=-1)
    mk = np.asarray(model.marker_local_m, np.float64)[acr]
    e = np.maximum(elev - np.deg2rad(d.rhythm_onset_deg), 0.0)
    ex, ry = d.clavicle_elevation_gain * e, d.clavicle_retraction_gain * e
    sc = np.asarray(body.sc_joint_m[0], np.float64)
    R_cl = Rotation.from_euler("XY", np.c_[-ex, -ry]).as_matrix()  # intrinsic: elevation, then retraction
    expected = np.linalg.norm(np.einsum("tij,j->ti", R_cl, mk - sc) - (mk - sc), axis=-1)
    np.testing.assert_allclose(got, expected, atol=5e-6)
    assert np.all(got[:3] < 1e-6) and 0.01 < got[4] < 0.05  # a few cm at 90 deg, as the shoulder shrugs
    assert 0.12 < np.linalg.norm(mk - sc) < 0.18  # the clavicle's length (SC to AC)


def test_ik_on_the_true_markers_is_no_longer_exact_but_bounded():
    """Calibration on the first second + IK on the generator's *true* markers: nonzero angle error
    (the fitting model cannot represent the generator), bounded; with the exact config it is ~0."""
    from humar_jax.ik.run import run_ik
    from humar_jax.synth import sessions as S
    from humar_jax.synth.render import RenderConfig, render_trial

    cfg = S.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=30.0, rate_hz=10.0)
    subj = S.sample_subjects(cfg, 4)[0]
    cues = S.deal_cue_kinds(cfg, 4)[0, 0]
    rmse = {}
    for name, body in (("generator", GB.default_config()), ("exact", GB.exact_config())):
        tr = render_trial(cfg, RenderConfig(body=body), subj, 0, cues, seed=4)
        ik = run_ik(tr["markers_world_m"].astype(np.float64), list(topo.MARKER_NAMES), tr["time_s"],
                    height_m=subj.height_m, mass_kg=subj.mass_kg, static=(0, 10), rescale=False, progress=False)
        rmse[name] = np.sqrt(np.nanmean(np.rad2deg(ik.q_rad - tr["q_rad"]) ** 2, axis=0))
    assert rmse["exact"].max() < 0.5
    g = dict(zip(DOF_NAMES, rmse["generator"]))
    assert 0.5 < np.mean(rmse["generator"]) < 10.0
    assert max(g["knee_flexion_r"], g["knee_flexion_l"], g["hip_flexion_r"], g["hip_flexion_l"]) < 10.0
