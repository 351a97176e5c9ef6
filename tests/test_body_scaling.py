"""Segment rescaling to a motion trial (humar_jax.body.scaling).

References: marker-pair distances computed here in NumPy float64 from the trial itself (the
closed form the rescaled model must reproduce), and the real Pose2Sim demo, where the static
trial's triangulation disagrees with the motion trial's.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from conftest import require_glob

from humar_jax.body import topology as topo
from humar_jax.body.fk import forward_kinematics_jit, standing_root
from humar_jax.body.model import default_model
from humar_jax.body.scaling import rescale_to_trial
from humar_jax.io.trc import read_trc_world
from humar_jax.ik.run import build_model, run_ik

NAMES = list(topo.MARKER_NAMES)


def _dist(p, a, b):
    """Median over frames of |mean(a) - mean(b)| (NumPy float64), ``p`` (T, 43, 3)."""
    ia, ib = [NAMES.index(n) for n in a], [NAMES.index(n) for n in b]
    return float(np.median(np.linalg.norm(p[:, ia].mean(1) - p[:, ib].mean(1), axis=-1)))


PAIRS = {  # marker pairs whose distance does not depend on the pose
    "thigh r": (("RHJC_study",), ("r_knee_study", "r_mknee_study")),
    "shank l": (("L_knee_study", "L_mknee_study"), ("L_ankle_study", "L_mankle_study")),
    "forearm r": (("r_lelbow_study", "r_melbow_study"), ("r_lwrist_study", "r_mwrist_study")),
    "pelvis width": (("r.ASIS_study",), ("L.ASIS_study",)),
    "shoulder width": (("r_shoulder_study",), ("L_shoulder_study",)),
}


def _markers(model, q):
    fk = forward_kinematics_jit(model, standing_root(model), jnp.asarray(q, jnp.float32))
    return np.asarray(fk.markers_world_m, dtype=np.float64)


def test_rescale_reproduces_the_trials_marker_distances():
    """A 1.72 m template rescaled to a trial of the 1.90 m template (in varied poses, with
    noise) has the trial's median marker distances."""
    rng = np.random.default_rng(3)
    tall, small = default_model(1.90, 80.0), default_model(1.72, 70.0)
    lim = np.asarray(tall.q_limits_rad)
    trial = np.stack([_markers(tall, rng.uniform(0.3 * lim[:, 0], 0.3 * lim[:, 1])) for _ in range(6)])
    trial = trial + rng.normal(0, 0.002, trial.shape)
    trial[2, NAMES.index("r_knee_study")] = np.nan  # a missing marker in one frame is ignored
    scaled, factors = rescale_to_trial(small, trial, NAMES)
    own = _markers(scaled, np.zeros(22))[None]
    ok = np.isfinite(trial).all(-1).all(-1)
    for name, (a, b) in PAIRS.items():
        want = _dist(trial[ok], a, b) if name == "thigh r" else _dist(trial, a, b)
        assert abs(_dist(own, a, b) - want) < 0.5e-3, name
        assert factors[name] == pytest.approx(want / _dist(_markers(small, np.zeros(22))[None], a, b), rel=2e-3)
    # lengths scale with stature in de Leva's table: the thigh factor is about 1.90 / 1.72
    assert factors["thigh r"] == pytest.approx(1.90 / 1.72, rel=0.02)
    # idempotent: a second rescale changes nothing
    _, again = rescale_to_trial(scaled, trial, NAMES)
    assert all(abs(v - 1.0) < 1e-3 for v in again.values()), again


def test_implausible_factor_is_reported_not_applied():
    model = default_model(1.72, 70.0)
    trial = _markers(model, np.zeros(22))[None].repeat(2, 0)
    knee = [NAMES.index("r_knee_study"), NAMES.index("r_mknee_study")]
    trial[:, knee] += np.array([0.0, 0.0, -1.0])  # knee markers 1 m lower: thigh ~3.4 x longer
    scaled, factors = rescale_to_trial(model, trial, NAMES)
    assert factors["thigh r"] > 1.6
    np.testing.assert_allclose(np.asarray(scaled.joint_offset_m[topo.SEG["tibia_r"]]),
                               np.asarray(model.joint_offset_m[topo.SEG["tibia_r"]]), atol=1e-7)


def test_pose2sim_static_trial_rescaled_to_the_motion_trial(shared_data):
    """The demo's static trial is triangulated shorter in the thigh than the balancing trial
    (OpenPose hip-knee 368 vs 415 mm); rescaling removes a third of the marker RMS."""
    base = shared_data / "pose2sim_demo" / "S00_P00_SingleParticipant"
    trcs = require_glob(base / "S00_P00_T01_BalancingTrial" / "pose-3d", "*_LSTM.trc")
    statics = require_glob(base / "S00_P00_T00_StaticTrial" / "pose-3d", "*_LSTM.trc")
    st, ps, _ = read_trc_world(statics[0])
    trc, p, _ = read_trc_world(trcs[0])
    model = build_model(ps, st.names, 1.72, 70.0, (0, st.num_frames))
    names = list(trc.names)
    hjc, kn = names.index("LHJC_study"), [names.index("L_knee_study"), names.index("L_mknee_study")]
    trial_thigh = np.median(np.linalg.norm(p[:, hjc] - p[:, kn].mean(1), axis=-1))
    assert float(model.segment_length_m("femur_l")) < 0.9 * trial_thigh  # the mismatch
    plain = run_ik(p, trc.names, trc.time_s, model=model, rescale=False)
    scaled = run_ik(p, trc.names, trc.time_s, model=model)
    assert scaled.scale_factors["thigh l"] == pytest.approx(
        trial_thigh / float(model.segment_length_m("femur_l")), rel=0.01)
    assert float(scaled.model.segment_length_m("femur_l")) == pytest.approx(trial_thigh, abs=2e-3)
    rms_plain, rms_scaled = np.nanmedian(plain.residual_rms_m), np.nanmedian(scaled.residual_rms_m)
    assert rms_scaled < 0.75 * rms_plain, (rms_plain, rms_scaled)  # measured: 32.8 -> 21.2 mm
