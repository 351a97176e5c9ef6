"""OpenSim .mot I/O: our writer read back by OpenSim itself, OpenSim's own files read by us."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import import_opensim, require

from humar_jax.body.dofs import DOF_NAMES, ROOT_NAMES
from humar_jax.io.mot import MOT_COLUMNS, mot_column, read_humar_mot, read_mot, write_mot
from humar_jax.errors import InputFileError


def _random_motion(n=7, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 60.0
    root = np.concatenate([rng.normal(size=(n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))], axis=1)
    q = rng.uniform(-1.5, 1.5, (n, len(DOF_NAMES)))
    return t, root, q


def test_write_read_round_trip(tmp_path):
    t, root, q = _random_motion()
    path = write_mot(tmp_path / "a.mot", t, root, q)
    columns, data, in_degrees = read_mot(path)
    assert columns == ("time",) + ROOT_NAMES + DOF_NAMES == ("time",) + MOT_COLUMNS
    assert in_degrees
    # translations in metres, angles in degrees (NumPy float64 reference)
    np.testing.assert_allclose(mot_column(columns, data, "pelvis_ty"), root[:, 1], atol=1e-8)
    np.testing.assert_allclose(mot_column(columns, data, "pelvis_list"), np.degrees(root[:, 4]), atol=1e-7)
    np.testing.assert_allclose(mot_column(columns, data, "knee_flexion_l"),
                               np.degrees(q[:, DOF_NAMES.index("knee_flexion_l")]), atol=1e-7)
    t2, root2, q2 = read_humar_mot(path)
    np.testing.assert_allclose(t2, t, atol=1e-8)
    np.testing.assert_allclose(root2, root, atol=1e-8)
    np.testing.assert_allclose(q2, q, atol=1e-8)


def test_opensim_reads_our_file(tmp_path):
    osim = import_opensim()
    t, root, q = _random_motion(5, seed=1)
    path = write_mot(tmp_path / "b.mot", t, root, q)
    table = osim.TimeSeriesTable(str(path))
    assert table.getNumRows() == 5
    labels = tuple(table.getColumnLabels())
    assert labels == MOT_COLUMNS
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    col = table.getDependentColumn("hip_flexion_r").to_numpy()
    np.testing.assert_allclose(col, np.degrees(q[:, DOF_NAMES.index("hip_flexion_r")]), atol=1e-7)
    np.testing.assert_allclose(np.asarray(table.getIndependentColumn()), t, atol=1e-8)


def test_reads_opensim_files(shared_data):
    walk = require(shared_data / "opencap_walk" / "walk.mot")
    columns, data, in_degrees = read_mot(walk)
    assert in_degrees and data.shape == (222, 42)
    assert columns[:7] == ("time", "pelvis_tilt", "pelvis_list", "pelvis_rotation",
                           "pelvis_tx", "pelvis_ty", "pelvis_tz")
    # independent reference: the same file through OpenSim's own parser
    osim = import_opensim()
    table = osim.TimeSeriesTable(str(walk))
    np.testing.assert_allclose(mot_column(columns, data, "knee_angle_r"),
                               table.getDependentColumn("knee_angle_r").to_numpy(), atol=1e-9)
    ref = require(shared_data / "pose2sim_demo" / "S00_P00_SingleParticipant" / "S00_P00_OpenSim_reference"
                  / "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot")
    columns, data, in_degrees = read_mot(ref)
    assert in_degrees and data.shape == (100, 69) and "hip_flexion_l" in columns


def test_bad_files(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        read_mot(tmp_path / "missing.mot")
    bad = tmp_path / "bad.mot"
    bad.write_text("Coordinates\nversion=1\ntime\ta\n0\t1\n")
    with pytest.raises(InputFileError, match="endheader"):
        read_mot(bad)
    t, root, q = _random_motion(4)
    good = write_mot(tmp_path / "good.mot", t, root, q)
    text = good.read_text().splitlines()
    truncated = tmp_path / "truncated.mot"
    truncated.write_text("\n".join(text[:-1]) + "\n" + text[-1][: len(text[-1]) // 2] + "\n")
    with pytest.raises(InputFileError, match="truncated"):
        read_mot(truncated)
    short = tmp_path / "short.mot"
    short.write_text("\n".join(text[:-1]) + "\n")  # a whole row missing: nRows disagrees
    with pytest.raises(InputFileError, match="nRows=4"):
        read_mot(short)
    nonnum = tmp_path / "nonnum.mot"
    nonnum.write_text("\n".join(text[:-1] + [text[-1].replace("\t", "\tx", 1)]) + "\n")
    with pytest.raises(InputFileError, match="non-numeric"):
        read_mot(nonnum)
    with pytest.raises(ValueError, match="q_rad"):
        write_mot(tmp_path / "c.mot", t, root, q[:, :5])
