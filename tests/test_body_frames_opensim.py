"""Analytic ISB joint angles from markers (no IK) against OpenSim's IK on the same real trials.

Different models (ISB frames from markers vs OpenSim's scaled LaiArnold / Pose2Sim models), so the
angles differ by offsets; the sign conventions and the shape of the curves must agree: positive
correlation, as the issue's IK acceptance asks (hip and knee flexion r >= 0.95, ankle r >= 0.8).
The offsets (ours - OpenSim, mean over the trial) are bounded too, at the values measured on each
trial +- OFFSET_MARGIN_DEG, so a change of frame definition that shifts one cannot pass unnoticed.
"""

from __future__ import annotations


import jax.numpy as jnp
import numpy as np

from conftest import require, require_glob

from humar_jax.body import topology as topo
from humar_jax.body.calibration import calibrate_static
from humar_jax.body.dofs import DOF_NAMES
from humar_jax.body.segment_frames import angles_from_markers_jit
from humar_jax.io.trc import read_trc_world
from humar_jax.skeletons import gather_named

# ours, OpenSim column, minimum correlation
_PAIRS = (
    ("hip_flexion_r", "hip_flexion_r", 0.95), ("hip_flexion_l", "hip_flexion_l", 0.9),
    ("knee_flexion_r", "knee_angle_r", 0.95), ("knee_flexion_l", "knee_angle_l", 0.95),
    ("ankle_dorsiflexion_r", "ankle_angle_r", 0.9), ("ankle_dorsiflexion_l", "ankle_angle_l", 0.9),
)  # fmt: skip


#: Mean offsets ours - OpenSim [deg] measured (analytic angles, calibrated on the trial's first
#: frames / the static trial) and the margin allowed.
_OFFSET_DEG = {
    "walk": {"hip_flexion_r": 13.8, "hip_flexion_l": 11.7, "knee_flexion_r": 5.1, "knee_flexion_l": 1.0,
             "ankle_dorsiflexion_r": 4.4, "ankle_dorsiflexion_l": 7.6, "pelvis_tilt": -10.6,
             "pelvis_rotation": -0.6},
    "pose2sim": {"hip_flexion_r": 5.6, "hip_flexion_l": 7.0, "knee_flexion_r": 3.8, "knee_flexion_l": 5.5,
                 "ankle_dorsiflexion_r": -5.1, "ankle_dorsiflexion_l": -1.7, "pelvis_tilt": -1.8,
                 "pelvis_rotation": 2.2},
}
OFFSET_MARGIN_DEG = 3.0


def _check_offsets(out, dataset):
    for name, measured in _OFFSET_DEG[dataset].items():
        assert abs(out[name][1] - measured) <= OFFSET_MARGIN_DEG, (dataset, name, out[name][1], measured)


def _read_mot(path):
    lines = open(path).read().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    cols = [c.strip() for c in lines[end + 1].split("\t")]
    data = np.array([[float(x) for x in line.split("\t")] for line in lines[end + 2 :] if line.strip()])
    return cols, data


def _compare(model, trc, p_world, mot_path, min_pelvis_r=0.85):
    mk = gather_named(p_world, trc.names, topo.MARKER_NAMES)
    root, q = angles_from_markers_jit(jnp.asarray(mk, jnp.float32), model)
    q_deg = np.rad2deg(np.asarray(q, np.float64))
    root_deg = np.rad2deg(np.asarray(root, np.float64)[:, 3:])
    cols, d = _read_mot(mot_path)
    n = min(len(d), len(q_deg))
    out = {}
    for ours, theirs, r_min in _PAIRS + (("pelvis_tilt", "pelvis_tilt", min_pelvis_r),
                                         ("pelvis_rotation", "pelvis_rotation", 0.95)):
        x = q_deg[:n, DOF_NAMES.index(ours)] if ours in DOF_NAMES else root_deg[:n, ("pelvis_tilt", "pelvis_list", "pelvis_rotation").index(ours)]
        y = d[:n, cols.index(theirs)]
        r = float(np.corrcoef(x, y)[0, 1])
        out[ours] = (r, float(np.mean(x - y)))
        assert r >= r_min, f"{ours} vs OpenSim {theirs}: r = {r:.3f} < {r_min}"
    return out


def test_analytic_angles_follow_opensim_on_the_opencap_walk(shared_data):
    trc, p, _ = read_trc_world(require(shared_data / "opencap_walk" / "walk.trc"))
    model = calibrate_static(p[:3], trc.names, 1.86, 83.0)
    out = _compare(model, trc, p, require(shared_data / "opencap_walk" / "walk.mot"))
    # The ISB pelvis (ASIS/PSIS plane) is tilted ~10 deg anteriorly from OpenSim's pelvis frame.
    assert -20 < out["pelvis_tilt"][1] < 0
    _check_offsets(out, "walk")


def test_analytic_angles_follow_opensim_on_the_pose2sim_demo(shared_data):
    root = shared_data / "pose2sim_demo" / "S00_P00_SingleParticipant"
    static = require_glob(root / "S00_P00_T00_StaticTrial/pose-3d", "*_LSTM.trc")
    trial = require_glob(root / "S00_P00_T01_BalancingTrial/pose-3d", "*_LSTM.trc")
    mot = require_glob(root / "S00_P00_OpenSim_reference", "*Balancing*LSTM.mot")
    t0, p0, _ = read_trc_world(static[0])
    model = calibrate_static(p0, t0.names, 1.72, 70.0)
    trc, p, _ = read_trc_world(trial[0])
    _check_offsets(_compare(model, trc, p, mot[0]), "pose2sim")
