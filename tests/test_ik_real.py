"""IK on real data, OpenSim as the reference (skipped when ../shared/data is absent).

The references are other models (OpenCap's scaled LaiArnold, Pose2Sim's scaled model), so besides
the correlation (the motion agrees) each comparison bounds the mean offset (ours - OpenSim) at the
value measured on this data +- OFFSET_MARGIN_DEG: the offsets are the near-constant rotations
between our landmark-built ISB frames and OpenSim's generic bones (e.g. +13.8 / +12.3 deg hip
flexion on the walk, mirroring the -13.4 deg pelvis tilt), documented in docs/ik.md; a change that
moves one by more than the margin must say why. Against OpenSim's IK on *our own* exported model
the angles agree to < 1 deg instead (tests/test_osim_export.py).

* The root convention (docs/conventions.md) checked against OpenSim itself: pelvis coordinates set
  on the scaled LaiArnold model, the pelvis body's transform read back in ground.
* OpenCap's walk (augmented markers) vs OpenCap's OpenSim IK ``walk.mot``.
* Pose2Sim's demo balancing trial (LSTM markers), our model calibrated on its static trial and
  rescaled to the balancing trial, vs Pose2Sim's OpenSim reference ``.mot``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import import_opensim, require, require_glob

from humar_jax.body import topology as topo
from humar_jax.conventions import C_WORLD_YUP
from humar_jax.body.dofs import DOF_NAMES
from humar_jax.body.fk import forward_kinematics
from humar_jax.body.model import default_model
from humar_jax.io.mot import mot_column, read_mot
from humar_jax.io.trc import read_trc_world
from humar_jax.ik.run import auto_calibrate, build_model, run_ik

# ours -> OpenSim column (all positive in flexion / dorsiflexion on both models)
PAIRS = {f"{a}_{s}": f"{b}_{s}" for s in "rl" for a, b in (
    ("hip_flexion", "hip_flexion"), ("knee_flexion", "knee_angle"), ("ankle_dorsiflexion", "ankle_angle"))}
GATE = {"hip_flexion": 0.95, "knee_flexion": 0.95, "ankle_dorsiflexion": 0.8}
#: Mean offsets ours - OpenSim [deg] measured on each data set (docs/ik.md), and the margin allowed.
OFFSET_DEG = {
    "walk": {"hip_flexion_r": 13.8, "hip_flexion_l": 12.3, "knee_flexion_r": 3.3, "knee_flexion_l": 0.4,
             "ankle_dorsiflexion_r": 6.3, "ankle_dorsiflexion_l": 9.2},
    "walk_auto": {"hip_flexion_r": 13.2, "hip_flexion_l": 11.6, "knee_flexion_r": 2.6, "knee_flexion_l": 0.6,
                  "ankle_dorsiflexion_r": 4.5, "ankle_dorsiflexion_l": 7.6},
    "pose2sim": {"hip_flexion_r": 5.2, "hip_flexion_l": 10.0, "knee_flexion_r": 3.9, "knee_flexion_l": 7.7,
                 "ankle_dorsiflexion_r": -5.8, "ankle_dorsiflexion_l": -2.4},
}
OFFSET_MARGIN_DEG = 3.0
WALK = "opencap_walk/LaiArnoldModified2017_poly_withArms_weldHand_scaled.osim"


def agreement(run, mot_path) -> tuple[dict[str, float], dict[str, float]]:
    """Per compared DoF, the correlation and the mean offset ours - OpenSim [deg]."""
    columns, data, in_degrees = read_mot(mot_path)
    assert in_degrees
    t_ref = mot_column(columns, data, "time")
    r, offset = {}, {}
    for ours, theirs in PAIRS.items():
        ref = np.interp(run.time_s, t_ref, mot_column(columns, data, theirs), left=np.nan, right=np.nan)
        est = np.degrees(run.q_rad[:, DOF_NAMES.index(ours)])
        ok = np.isfinite(ref) & np.isfinite(est)
        assert ok.sum() > 50
        r[ours] = float(np.corrcoef(est[ok], ref[ok])[0, 1])
        offset[ours] = float(np.mean(est[ok] - ref[ok]))
    return r, offset


def check_agreement(run, mot_path, dataset: str) -> None:
    r, offset = agreement(run, mot_path)
    for name, value in r.items():
        assert value >= next(g for k, g in GATE.items() if name.startswith(k)), (name, value, r)
    for name, measured in OFFSET_DEG[dataset].items():
        assert abs(offset[name] - measured) <= OFFSET_MARGIN_DEG, (dataset, name, offset[name], measured, offset)


def test_root_convention_matches_opensim(shared_data):
    osim = import_opensim()
    model_path = require(shared_data / WALK)
    m = osim.Model(str(model_path))
    state = m.initSystem()
    coords = m.getCoordinateSet()
    body = default_model()
    C = C_WORLD_YUP
    rng = np.random.default_rng(0)
    for _ in range(5):
        # within the model's coordinate ranges (OpenSim clamps pelvis_ty to [-1, 2] m)
        root = np.concatenate([rng.uniform(-0.9, 0.9, 3), rng.uniform(-1.5, 1.5, 3)])
        for name, v in zip(("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list",
                            "pelvis_rotation"), root):
            coords.get(name).setValue(state, float(v))
        m.realizePosition(state)
        T = m.getBodySet().get("pelvis").getTransformInGround(state)
        R_osim = np.array([[T.R().get(i, j) for j in range(3)] for i in range(3)])
        p_osim = np.array([T.p().get(i) for i in range(3)])
        fk = forward_kinematics(body, jnp.asarray(root, jnp.float32), jnp.zeros(22, jnp.float32))
        np.testing.assert_allclose(np.asarray(fk.R_world_segment[topo.SEG["pelvis"]]), C @ R_osim, atol=1e-5)
        np.testing.assert_allclose(np.asarray(fk.p_world_segment_m[topo.SEG["pelvis"]]), C @ p_osim, atol=1e-5)


@pytest.fixture(scope="module")
def walk(shared_data):
    trc_path = require(shared_data / "opencap_walk" / "walk.trc")
    mot_path = require(shared_data / "opencap_walk" / "walk.mot")
    trc, p, up = read_trc_world(trc_path)
    assert up == "y"
    run = run_ik(p, trc.names, trc.time_s, height_m=1.86, mass_kg=83.0)  # sessionMetadata.yaml
    return trc, p, mot_path, run


def test_opencap_walk_vs_opensim(walk):
    _, _, mot_path, run = walk
    assert len(run.markers_used) == 43
    assert np.all(np.isfinite(run.q_rad))
    assert np.nanmedian(run.residual_rms_m) < 0.030  # measured 24.2 mm; OpenSim (its scaled model): 22.8 mm
    check_agreement(run, mot_path, "walk")


def test_opencap_walk_auto_calibration(walk):
    trc, p, mot_path, default_run = walk
    model, label = auto_calibrate(p, trc.names, trc.time_s, 1.86, 83.0)
    run = run_ik(p, trc.names, trc.time_s, model=model)
    assert label.startswith("frames ")  # a window of the trial beat the height/mass template
    assert np.nanmedian(run.residual_rms_m) < np.nanmedian(default_run.residual_rms_m)
    check_agreement(run, mot_path, "walk_auto")


def test_pose2sim_demo_vs_opensim(shared_data):
    base = shared_data / "pose2sim_demo" / "S00_P00_SingleParticipant"
    trcs = require_glob(base / "S00_P00_T01_BalancingTrial" / "pose-3d", "*_LSTM.trc")
    statics = require_glob(base / "S00_P00_T00_StaticTrial" / "pose-3d", "*_LSTM.trc")
    mots = require_glob(base / "S00_P00_OpenSim_reference", "*LSTM.mot")
    st, ps, _ = read_trc_world(statics[0])
    model = build_model(ps, st.names, 1.72, 70.0, (0, st.num_frames))
    trc, p, _ = read_trc_world(trcs[0])
    run = run_ik(p, trc.names, trc.time_s, model=model)  # segments rescaled to the trial (default)
    assert np.all(np.isfinite(run.q_rad))
    # OpenSim with Pose2Sim's scaled model fits these markers at 25.3 mm (bench, same weights)
    assert np.nanmedian(run.residual_rms_m) < 0.025
    check_agreement(run, mots[0], "pose2sim")
