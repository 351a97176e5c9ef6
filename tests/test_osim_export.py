"""The exported OpenSim model (``humar_jax.body.osim``, ``humar ik --osim-out``) against OpenSim 4.6.

* OpenSim loads the model: our coordinate names, ranges and clamping, 12 bodies, the 43 markers on
  their segments, the subject's mass.
* OpenSim's forward kinematics of the exported model = ours (markers, random poses within the
  limits, a subject with non-zero static joint constants), and flexion is positive in OpenSim too.
* Our ``.mot`` of the OpenCap walk, read by OpenSim's ``Storage`` and converted by OpenSim's own
  degree->radian rule (as the GUI and AnalyzeTool do), drives the model to our FK's markers.
* OpenSim's ``InverseKinematicsSolver`` on the exported model and the walk markers, with our marker
  weights, vs our IK (and the ``InverseKinematicsTool``'s ``.mot``, read by our reader); SciPy's float64 bounded least squares on the same model is the arbiter where
  the two differ (the flat shoulder-rotation / pronation valley of a near-straight elbow).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import import_opensim, require

from humar_jax import cli
from humar_jax.body import topology as topo
from humar_jax.body.dofs import DOF_NAMES, ROOT_NAMES
from humar_jax.body.fk import forward_kinematics, forward_kinematics_batch
from humar_jax.body.model import MARKER_NAMES, default_model
from humar_jax.body.osim import opensim_ik, write_osim
from humar_jax.conventions import C_WORLD_YUP
from humar_jax.ik.run import map_markers, run_ik
from humar_jax.ik.solve import opencap_marker_weights
from humar_jax.io.mot import read_humar_mot, write_mot
from humar_jax.io.trc import read_trc_world, write_trc

NAMES = ROOT_NAMES + DOF_NAMES
#: DoFs where OpenSim's IK and ours agree to < 1 deg RMSE on the walk (the issue's bound).
#: Not in it: shoulder_rotation and forearm_pronation (see test_opensim_ik_on_the_exported_model).
VALLEY = {f"{n}_{s}" for n in ("shoulder_rotation", "forearm_pronation") for s in "rl"}


@pytest.fixture(scope="module")
def osim():
    osim = import_opensim()  # no opensim.log next to the inputs or in the repository
    osim.Logger.setLevelString("warn")
    return osim


def _subject_with_constants(seed=0):
    """The template with non-zero static joint rotations (varus, torsion, carrying angle...)."""
    m = default_model(1.86, 83.0)
    const = np.random.default_rng(seed).uniform(-0.2, 0.2, (topo.NUM_SEGMENTS, 3))
    return dataclasses.replace(m, joint_const_rad=jnp.asarray(const, jnp.float32))


def _load(osim, path):
    model = osim.Model(str(path))
    return model, model.initSystem()


def _set_pose(model, state, x):
    coords = model.getCoordinateSet()
    for n, v in zip(NAMES, x):
        coords.get(n).setValue(state, float(v), False)
    model.realizePosition(state)


def _markers_world(model, state) -> np.ndarray:
    """``(43, 3)`` OpenSim's marker locations in ground, mapped to our Z-up world, MARKER_NAMES order."""
    ms = model.getMarkerSet()
    p = np.array([[ms.get(n).getLocationInGround(state).get(k) for k in range(3)] for n in MARKER_NAMES])
    return p @ C_WORLD_YUP.T


def _fk64(model, x) -> np.ndarray:
    with jax.enable_x64(True):
        m = model.astype(jnp.float64)
        x = jnp.asarray(x, jnp.float64)
        if x.ndim == 1:
            return np.asarray(forward_kinematics(m, x[:6], x[6:]).markers_world_m)
        return np.asarray(forward_kinematics_batch(m, x[:, :6], x[:, 6:]).markers_world_m)


def test_opensim_loads_the_exported_model(osim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    body = _subject_with_constants()
    model, state = _load(osim, write_osim(tmp_path / "subject.osim", body))
    coords = model.getCoordinateSet()
    assert sorted(coords.get(i).getName() for i in range(coords.getSize())) == sorted(NAMES)
    lim = np.asarray(body.q_limits_rad, np.float64)
    for d, n in enumerate(DOF_NAMES):
        c = coords.get(n)
        assert c.getMotionType() == osim.Coordinate.Rotational, n
        np.testing.assert_allclose([c.getRangeMin(), c.getRangeMax()], lim[d], atol=1e-7, err_msg=n)
        assert c.get_clamped(), n
    for n in ROOT_NAMES:
        assert coords.get(n).getMotionType() == (osim.Coordinate.Translational if n.endswith(("tx", "ty", "tz"))
                                                 else osim.Coordinate.Rotational), n
        assert not coords.get(n).get_clamped(), n
    bodies = model.getBodySet()
    assert sorted(bodies.get(i).getName() for i in range(bodies.getSize())) == sorted(topo.SEGMENT_NAMES)
    np.testing.assert_allclose(model.getTotalMass(state), float(np.sum(body.segment_mass_kg)), rtol=1e-6)
    ms = model.getMarkerSet()
    assert ms.getSize() == 43
    for i, n in enumerate(MARKER_NAMES):
        assert ms.get(n).getParentFrameName().endswith(topo.SEGMENT_NAMES[topo.MARKER_SEGMENT[i]]), n
    # the GUI has something to draw (one ellipsoid per body), and the default pose stands on the floor
    model.realizePosition(state)
    drawn = osim.ArrayDecorativeGeometry()
    model.generateDecorations(True, model.getDisplayHints(), state, drawn)
    assert drawn.size() >= topo.NUM_SEGMENTS
    assert 0.0 <= min(ms.get(n).getLocationInGround(state).get(1) for n in MARKER_NAMES) < 0.1


@pytest.mark.parametrize("subject", ["template", "static_constants"])
def test_opensim_markers_equal_our_fk(osim, tmp_path, monkeypatch, subject):
    """Random poses inside the limits (and a free root): OpenSim's markers = ours, measured ~5e-16 m."""
    monkeypatch.chdir(tmp_path)
    body = default_model(1.86, 83.0) if subject == "template" else _subject_with_constants(1)
    model, state = _load(osim, write_osim(tmp_path / "m.osim", body))
    lim = np.asarray(body.q_limits_rad, np.float64)
    rng = np.random.default_rng(2)
    for _ in range(8):
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.5, 1.5, 3), rng.uniform(lim[:, 0], lim[:, 1])])
        _set_pose(model, state, x)
        err = np.linalg.norm(_markers_world(model, state) - _fk64(body, x), axis=1)
        assert err.max() < 1e-6, (err.max(), MARKER_NAMES[int(err.argmax())])


def test_flexion_is_positive_in_opensim(osim, tmp_path, monkeypatch):
    """docs/conventions.md signs, read in OpenSim's ground (X anterior, Y up): positive hip flexion
    moves the knee forward, knee flexion the ankle backward, dorsiflexion the toe up, elbow flexion
    the wrist forward, hip adduction the right knee towards the midline (ground -Z)."""
    monkeypatch.chdir(tmp_path)
    model, state = _load(osim, write_osim(tmp_path / "m.osim", default_model()))
    ms = model.getMarkerSet()

    def moved(dof, marker, axis):
        x = np.zeros(28)
        _set_pose(model, state, x)
        p0 = ms.get(marker).getLocationInGround(state).get(axis)
        x[6 + DOF_NAMES.index(dof)] = 0.3
        _set_pose(model, state, x)
        return ms.get(marker).getLocationInGround(state).get(axis) - p0

    for s, S in (("r", "r"), ("l", "L")):
        assert moved(f"hip_flexion_{s}", f"{S}_knee_study", 0) > 0.05
        assert moved(f"knee_flexion_{s}", f"{S}_ankle_study", 0) < -0.05
        assert moved(f"ankle_dorsiflexion_{s}", f"{S}_toe_study", 1) > 0.02
        assert moved(f"elbow_flexion_{s}", f"{S}_lwrist_study", 0) > 0.03
    assert moved("hip_adduction_r", "r_knee_study", 2) < -0.05
    assert moved("hip_adduction_l", "L_knee_study", 2) > 0.05


@pytest.fixture(scope="module")
def walk(osim, shared_data, tmp_path_factory):
    trc_path = require(shared_data / "opencap_walk" / "walk.trc")
    trc, p, _ = read_trc_world(trc_path)
    run = run_ik(p, trc.names, trc.time_s, height_m=1.86, mass_kg=83.0)  # sessionMetadata.yaml
    out = tmp_path_factory.mktemp("walk")
    osim_path = write_osim(out / "walk.osim", run.model)
    mot_path = write_mot(out / "walk.mot", run.time_s, run.root, run.q_rad, model_file=osim_path)
    return trc_path, trc, p, run, osim_path, mot_path


def test_our_mot_plays_in_opensim(osim, walk, monkeypatch):
    trc_path, trc, p, run, osim_path, mot_path = walk
    monkeypatch.chdir(osim_path.parent)
    model, state = _load(osim, osim_path)
    sto = osim.Storage(str(mot_path))
    assert sto.isInDegrees()
    model.getSimbodyEngine().convertDegreesToRadians(sto)  # OpenSim's rule: rotational coordinates only
    arr = sto.getColumnLabels()
    labels = [arr.get(k) for k in range(arr.getSize())]  # "time" first
    assert labels[1:] == list(NAMES)
    assert sto.getSize() == len(run.time_s)
    worst = 0.0
    x_ours = np.concatenate([run.root, run.q_rad], 1)
    for i in range(0, sto.getSize(), 7):
        row = sto.getStateVector(i).getData()
        _set_pose(model, state, [row.get(k) for k in range(row.getSize())])
        worst = max(worst, float(np.linalg.norm(_markers_world(model, state) - _fk64(run.model, x_ours[i]), axis=1).max()))
    assert worst < 1e-6, worst  # < 1 mm asked; measured 8e-9 m (the file keeps 8 decimals of a degree)


def _optimiser(model):
    """``(targets (43, 3), x_start (28,)) -> (x, cost)``: the exact weighted least-squares optimum
    (SciPy TRF, float64, joint limits as bounds); the cost is ours and OpenSim's,
    ``sum_m w_m |marker_m - target_m|^2 / sum w``."""
    from scipy.optimize import least_squares

    with jax.enable_x64(True):
        m = model.astype(jnp.float64)
        w = np.asarray(opencap_marker_weights(), np.float64)
        sw = jnp.asarray(np.sqrt(w / w.sum()))
        res = jax.jit(lambda x, t: (sw[:, None] * (forward_kinematics(m, x[:6], x[6:]).markers_world_m - t)).ravel())
        jac = jax.jit(jax.jacfwd(res))
        lim = np.asarray(m.q_limits_rad)
    lo = np.concatenate([np.full(6, -np.inf), lim[:, 0]])
    hi = np.concatenate([np.full(6, np.inf), lim[:, 1]])

    def solve(targets_m, x_start):
        with jax.enable_x64(True):
            t = jnp.asarray(targets_m, jnp.float64)
            r = least_squares(lambda x: np.asarray(res(jnp.asarray(x), t)), np.clip(x_start, lo + 1e-9, hi - 1e-9),
                              jac=lambda x: np.asarray(jac(jnp.asarray(x), t)), bounds=(lo, hi),
                              xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=500)
        return r.x, 2 * r.cost

    return solve


def _angle_diff_deg(a, b):
    d = np.asarray(a) - np.asarray(b)
    d[:, 3:] = np.degrees((d[:, 3:] + np.pi) % (2 * np.pi) - np.pi)
    d[:, :3] *= 1e3  # translations in mm
    return d


def test_opensim_ik_on_the_exported_model(osim, walk, monkeypatch):
    """OpenSim's IK and ours on the same model, markers and weights: per-DoF RMSE over the walk.

    Measured (222 frames): pelvis 0.05-0.13 deg and 0.1-0.25 mm, lumbar flexion 0.21, hips / knees /
    ankles 0.06-0.18 deg, lumbar rotation 0.61, shoulder flexion / abduction 0.29-0.83, elbow
    0.65 / 0.81; shoulder rotation 1.9 / 3.0 and forearm pronation 4.4 / 5.8 deg (r / l). The last
    two are not a model difference: with the elbow near straight, shoulder rotation and pronation
    turn about nearly the same axis and the cost is flat along their difference; OpenSim's solver
    (accuracy 1e-5 or 1e-10 alike, also when started from our solution) stops short of the optimum
    there. The arbiter, on every 6th frame: SciPy float64 bounded least squares of the same cost,
    started from *OpenSim's* solution (from ours it meets the same point to 1e-5 deg). Measured:
    ours 0.01-0.24 deg (0.02-0.21 mm) from it in every coordinate, OpenSim's 0.04-5.3 deg.
    """
    trc_path, trc, p, run, osim_path, _ = walk
    monkeypatch.chdir(osim_path.parent)
    n = len(run.time_s)
    _, x_osim = opensim_ik(osim_path, trc_path, dict(zip(MARKER_NAMES, opencap_marker_weights())), n)
    x_ours = np.concatenate([run.root, run.q_rad], 1)
    rmse = dict(zip(NAMES, np.sqrt(np.mean(_angle_diff_deg(x_ours, x_osim) ** 2, axis=0))))
    for name in NAMES:  # translations in mm, rotations in deg
        if name not in VALLEY:
            assert rmse[name] < 1.0, (name, rmse[name], rmse)
    for name in VALLEY:  # measured 2.0-5.9 deg: bounded at measured + 2 deg, explained by the arbiter
        assert rmse[name] < (4.9 if "rotation" in name else 7.9), (name, rmse[name])

    targets, _ = map_markers(p, trc.names)
    frames = np.arange(0, n, 6)
    optimum = _optimiser(run.model)
    opt, cost_opt = zip(*(optimum(targets[i], x_osim[i]) for i in frames))
    opt, cost_opt = np.array(opt), np.array(cost_opt)
    w = np.asarray(opencap_marker_weights(), np.float64)

    def cost(x):
        return np.sum(w * np.sum((_fk64(run.model, x) - targets[frames]) ** 2, -1), -1) / w.sum()

    c_ours, c_osim = cost(x_ours[frames]), cost(x_osim[frames])
    assert np.all(c_ours >= cost_opt - 1e-12) and np.all(c_osim >= cost_opt - 1e-12)
    assert np.mean(c_ours <= c_osim + 1e-12) > 0.9, (c_ours - c_osim)
    to_opt_ours = dict(zip(NAMES, np.sqrt(np.mean(_angle_diff_deg(x_ours[frames], opt) ** 2, axis=0))))
    to_opt_osim = dict(zip(NAMES, np.sqrt(np.mean(_angle_diff_deg(x_osim[frames], opt) ** 2, axis=0))))
    for name in NAMES:
        assert to_opt_ours[name] < 0.5, (name, to_opt_ours[name], to_opt_ours)
    for name in VALLEY:
        assert to_opt_ours[name] < to_opt_osim[name], (name, to_opt_ours[name], to_opt_osim[name])


def test_cli_writes_the_model_and_refuses_to_overwrite_inputs(osim, walk, tmp_path, monkeypatch, capsys):
    trc_path, trc, p, *_ = walk
    short = write_trc(tmp_path / "walk60.trc", trc.names, p[:60], rate_hz=60.0, up="y")
    mot, model_path = tmp_path / "a.mot", tmp_path / "a.osim"
    assert cli.main(["ik", "--trc", str(short), "--out", str(mot), "--osim-out", str(model_path),
                     "--height", "1.86", "--mass", "83", "--quiet"]) == 0
    assert "OpenSim model: a.osim" in mot.read_text().split("endheader")[0]
    monkeypatch.chdir(tmp_path)
    model, state = _load(osim, model_path)
    table = osim.TimeSeriesTable(str(mot))  # OpenSim's reader accepts the header line
    assert tuple(table.getColumnLabels()) == NAMES and table.getNumRows() == 60
    assert not list(tmp_path.glob("*.tmp"))

    # OpenSim's InverseKinematicsTool on the exported model writes a .mot with our columns, which
    # read_humar_mot reads; its legs and pelvis agree with ours
    tool = osim.InverseKinematicsTool()
    tool.setModel(model)
    tool.setMarkerDataFileName(str(short))
    for n, w in zip(MARKER_NAMES, opencap_marker_weights()):
        task = osim.IKMarkerTask()
        task.setName(n)
        task.setWeight(float(w))
        tool.getIKTaskSet().cloneAndAppend(task)
    tool.setStartTime(0.0)
    tool.setEndTime(1e6)
    tool.setResultsDir(str(tmp_path))
    tool.setOutputMotionFileName(str(tmp_path / "opensim_ik.mot"))
    assert tool.run()
    t_os, root_os, q_os = read_humar_mot(tmp_path / "opensim_ik.mot")
    t_us, root_us, q_us = read_humar_mot(mot)
    np.testing.assert_allclose(t_os, t_us, atol=1e-6)
    d = _angle_diff_deg(np.concatenate([root_os, q_os], 1), np.concatenate([root_us, q_us], 1))
    rmse = dict(zip(NAMES, np.sqrt(np.mean(d**2, axis=0))))
    for name in NAMES:
        if name.startswith(("pelvis", "lumbar_flexion", "hip", "knee", "ankle")):
            assert rmse[name] < 1.0, (name, rmse[name])
    before = short.read_bytes()
    for args in (["--out", str(short)], ["--out", str(mot), "--osim-out", str(short)],
                 ["--out", str(mot), "--osim-out", str(mot)]):
        assert cli.main(["ik", "--trc", str(short), *args, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and ("is also the input" in err or "is also the output" in err) and "Traceback" not in err
    assert short.read_bytes() == before
