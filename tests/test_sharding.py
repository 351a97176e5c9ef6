"""Data parallelism over several devices (humar_jax.devices): sharded runs equal one device's.

The suite's process has one CPU device, and JAX fixes the device count when it loads, so the
sharded work runs in subprocesses (``tests/sharding_worker.py``) with
``XLA_FLAGS=--xla_force_host_platform_device_count=8``: 8 CPU devices in one process (the same SPMD
program a GPU host runs, none of its speed). Each part runs one device and a mesh and returns both;
the comparisons are here. Measured (Xeon, 2 cores, jax 0.10.2), and the bound asserted:

* training, 3 epochs x 6 steps, dropout and noise augmentation on: the loss curve on 2 and 8
  devices equals one device's to 1.1e-7 relative (bound 1e-5), validation loss to 2.4e-7 (1e-5),
  validation accuracy and the test labels identical, test probabilities to 3e-7 (1e-5); 99 % of
  the parameters to 3e-8 (1e-6); the worst parameter 8.6e-4 (bound 1e-2: Adam divides
  near-zero, rounding-level gradients by their own RMS, so a few parameters that do not matter
  to the outputs move by up to ~lr per step whatever the rounding);
* the fused pipeline, 3 streams x 200 frames on 2 devices (padded to 4): keypoints 7.4e-6 m,
  markers 1.5e-6 m (bound 1e-5, the vmapped-vs-single bound of test_fused), the IK residual's
  p95 2.3e-7 m (1e-5), labels, voted labels, flags and calibration windows identical;
* MJX, 3 worlds x 100 steps on 8 devices (padded to 8): tip 1.8e-7 m, qpos 1.8e-7 rad, qvel
  4.2e-6 rad/s (bounds 1e-5, 1e-5, 1e-4), modes and wipes identical.

Each part also reports where its arrays were (``x.sharding``, ``len(x.addressable_shards)``) and,
for training, the compiled program (an all-reduce; the batch at ``B / N`` per device). The rest
(refusals, padding, the single-process distributed path) runs here, on one device.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from humar_jax import devices as DV
from humar_jax.cli import main
from humar_jax.errors import ConfigError

WORKER = Path(__file__).with_name("sharding_worker.py")
N = 8


def _run_part(part: str, tmp_path: Path) -> tuple[dict, dict]:
    env = dict(os.environ)
    flags = [f for f in env.get("XLA_FLAGS", "").split() if "host_platform_device_count" not in f]
    env["XLA_FLAGS"] = " ".join(flags + [f"--xla_force_host_platform_device_count={N}"])
    env["JAX_PLATFORMS"] = "cpu"
    root = str(WORKER.parent.parent)  # this checkout's package, whatever `pip install -e` points at
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    out = tmp_path / f"{part}.npz"
    r = subprocess.run([sys.executable, str(WORKER), part, str(out)], env=env, capture_output=True, text=True,
                       timeout=600, cwd=WORKER.parent.parent)
    assert r.returncode == 0, f"worker {part} failed:\n{r.stderr[-4000:]}"
    d = np.load(out)
    return {k: d[k] for k in d.files if k != "info"}, json.loads(str(d["info"]))


@pytest.fixture(scope="module")
def train_run(tmp_path_factory):
    return _run_part("train", tmp_path_factory.mktemp("sh_train"))


@pytest.fixture(scope="module")
def fused_run(tmp_path_factory, augmenter_weights):
    return _run_part("fused", tmp_path_factory.mktemp("sh_fused"))


@pytest.fixture(scope="module")
def mjx_run(tmp_path_factory):
    pytest.importorskip("mujoco.mjx")
    return _run_part("mjx", tmp_path_factory.mktemp("sh_mjx"))


def _placed(p: dict, n: int, replicated: bool):
    assert p["n_shards"] == n, p
    assert p["replicated"] == replicated, p
    if not replicated:  # split along the data axis: each device holds 1/n of it
        axis = p["spec"].split(",").index(next(s for s in p["spec"].split(",") if "data" in s))
        assert p["shard_shape"][axis] * n == p["shape"][axis], p


# ---------------------------------------------------------------------------------------------
# training
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, N])
def test_sharded_training_gives_one_devices_loss_curve(train_run, n):
    a, info = train_run
    np.testing.assert_allclose(a[f"loss_{n}"], a["loss_1"], rtol=1e-5)
    assert a["loss_1"][-1] < a["loss_1"][0]  # it trained
    np.testing.assert_array_equal(a[f"val_acc_{n}"], a["val_acc_1"])
    np.testing.assert_allclose(a[f"val_loss_{n}"], a["val_loss_1"], atol=1e-5)
    for which in ("best", "last"):
        p, p1 = a[f"test_probs_{which}_{n}"], a[f"test_probs_{which}_1"]
        np.testing.assert_allclose(p, p1, atol=1e-5)
        np.testing.assert_array_equal(p.argmax(-1), p1.argmax(-1))
    dp = np.abs(a[f"params_{n}"] - a["params_1"])
    assert np.percentile(dp, 99) <= 1e-6 and dp.max() <= 1e-2, (np.percentile(dp, 99), dp.max())


@pytest.mark.parametrize("n", [2, N])
def test_training_really_runs_sharded(train_run, n):
    _, info = train_run
    assert info[f"sharded_epochs_{n}"] >= 3
    _placed(info[f"batches_placement_{n}"], n, replicated=False)  # (steps, B) split along B
    assert info[f"batches_placement_{n}"]["spec"] == "P(None, 'data')"
    _placed(info[f"frames_placement_{n}"], n, replicated=True)
    _placed(info[f"params_placement_{n}"], n, replicated=True)  # parameters stay replicated
    # the compiled SPMD program: per-device batch B / n, gradients all-reduced by the compiler
    assert info[f"hlo_all_reduce_{n}"] and info[f"hlo_local_batch_{n}"] and not info[f"hlo_global_batch_{n}"]
    _placed(info["params_placement_1"], 1, replicated=True)


def test_training_refuses_what_does_not_split(train_run):
    _, info = train_run
    assert "batch size 60 does not split over 8 devices" in info["refusals"]["indivisible"]
    assert "asked for 9, this process sees 8" in info["refusals"]["too_many"]


def test_the_train_command_reaches_train_group(train_run, tmp_path, monkeypatch, capsys):
    a, info = train_run
    # train_group(devices=None) inside default_devices(8), as `humar train --devices 8` runs it
    assert info["default_devices_sharded_epochs"] == 3
    np.testing.assert_array_equal(a["loss_default"], a[f"loss_{N}"])
    assert info["cli_refusal_rc"] == 2 and not info["cli_refusal_written"]
    assert info["cli_stderr"].strip().splitlines() == ["error: --batch 60 does not split over 8 devices (--devices 8): "
                                                       "use a multiple of 8"]
    # here (one device): the command sets that default around the drivers
    from humar_jax.pipeline import recognize

    seen = {}

    def fake_train_checkpoint(data, out, **kw):
        seen["mesh"], seen["default"] = DV.resolve(None), DV._DEFAULT.get()
        return dict(groups={})

    monkeypatch.setattr(recognize, "train_checkpoint", fake_train_checkpoint)
    (tmp_path / "ds").mkdir()
    (tmp_path / "ds" / "manifest.json").write_text("{}")
    monkeypatch.setattr("humar_jax.pipeline.recognition_data.open_dataset", lambda d: None)
    monkeypatch.setattr("humar_jax.pipeline.recognition_data.is_skeleton_dataset", lambda ds: False)
    rc = main(["train", "--data", str(tmp_path / "ds"), "--out", str(tmp_path / "x.msgpack"), "--devices", "all"])
    assert rc == 0, capsys.readouterr().err
    assert seen == dict(mesh=None, default=1)
    assert DV._DEFAULT.get() is None  # reset after the command


# ---------------------------------------------------------------------------------------------
# fused pipeline, MJX
# ---------------------------------------------------------------------------------------------


def _finite_close(a, b, tol):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
    m = np.isfinite(a)
    assert np.abs(a[m] - b[m]).max(initial=0.0) <= tol, np.abs(a[m] - b[m]).max()


def test_sharded_fused_streams_equal_one_device(fused_run):
    a, info = fused_run
    n = 2
    assert info["windows_2"] == info["windows_1"] and all(not isinstance(w, str) for w in info["windows_1"])
    assert a["kp_world_m_1"].shape[:2] == a[f"kp_world_m_{n}"].shape[:2] == (200, 3)  # padding dropped
    _finite_close(a[f"kp_world_m_{n}"], a["kp_world_m_1"], 1e-5)
    _finite_close(a[f"markers_world_m_{n}"], a["markers_world_m_1"], 1e-5)
    r, r1 = a[f"ik_rms_m_{n}"], a["ik_rms_m_1"]
    np.testing.assert_array_equal(np.isfinite(r), np.isfinite(r1))
    assert np.nanpercentile(np.abs(r - r1), 95) <= 1e-5
    for k in ("frame_label", "label", "flags"):
        np.testing.assert_array_equal(a[f"{k}_{n}"], a[f"{k}_1"])
    # the scans ran split over the mesh: 3 streams padded to 4, 2 per device
    for k in ("scan_in_placement", "scan_state_placement", "scan_out_placement"):
        _placed(info[f"{k}_{n}"], n, replicated=False)
    assert info[f"scan_state_placement_{n}"]["shape"][0] == 4
    # step_streams on the mesh (padded, padding dropped) = the unsharded scan's first frame
    assert info["step_state_shape"][0] == 3
    _finite_close(a[f"step_kp_world_m_{n}"], a["step_kp_world_m_1"], 1e-5)
    _finite_close(a[f"step_markers_world_m_{n}"], a["step_markers_world_m_1"], 1e-5)
    np.testing.assert_array_equal(a[f"step_flags_{n}"], a["step_flags_1"])


def test_sharded_mjx_rollouts_equal_one_device(mjx_run):
    a, info = mjx_run
    assert a[f"qpos_{N}"].shape == a["qpos_1"].shape == (3, 8)  # 3 worlds, padded to 8 and dropped
    assert np.abs(a[f"p_board_tip_m_{N}"] - a["p_board_tip_m_1"]).max() <= 1e-5
    assert np.abs(a[f"qpos_{N}"] - a["qpos_1"]).max() <= 1e-5
    assert np.abs(a[f"qvel_{N}"] - a["qvel_1"]).max() <= 1e-4
    np.testing.assert_array_equal(a[f"mode_{N}"], a["mode_1"])
    np.testing.assert_array_equal(a[f"wiped_{N}"], a["wiped_1"])
    _placed(info[f"commands_placement_{N}"], N, replicated=False)
    _placed(info[f"tip_placement_{N}"], N, replicated=False)
    _placed(info[f"model_placement_{N}"], N, replicated=True)
    assert "only the mjx backend" in info["c_refusal"]


# ---------------------------------------------------------------------------------------------
# one device: the helpers, refusals, the single-process distributed path
# ---------------------------------------------------------------------------------------------


def test_device_counts_and_refusals():
    assert DV.device_count(None) == DV.device_count(1) == DV.device_count("all") == 1
    assert DV.as_mesh(None) is None and DV.as_mesh(1) is None and DV.as_mesh("1") is None
    mesh = DV.make_mesh("all")
    assert mesh.axis_names == ("data",) and mesh.devices.size == 1
    assert DV.as_mesh(mesh).devices.tolist() == mesh.devices.tolist()  # a mesh is used even of one device
    for bad in (2, 0, -1, "two", 1.5, True):
        with pytest.raises(ConfigError):
            DV.device_count(bad)


def test_pad_to_multiple_repeats_the_last_entry():
    x = np.arange(6).reshape(3, 2)
    (p, q), n = DV.pad_to_multiple((x, x[:, 0]), 4)
    assert n == 3 and p.shape == (4, 2) and q.tolist() == [0, 2, 4, 4]
    np.testing.assert_array_equal(p[3], x[2])
    (p,), n = DV.pad_to_multiple((x,), 3)
    assert p is x and n == 3
    p, n = DV.pad_to_multiple(x, 4, axis=1)
    assert p.shape == (3, 4) and (p[:, 2:] == x[:, 1:]).all()
    with pytest.raises(ConfigError):
        DV.pad_to_multiple((x, x[:2]), 4)


def test_train_with_more_devices_than_present_is_one_error(tmp_path, capsys):
    args = ["train", "--data", str(tmp_path), "--out", str(tmp_path / "x.msgpack")]
    assert main(args + ["--devices", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: devices: asked for 2, this process sees 1"), err
    assert main(args + ["--coordinator", "localhost:1234"]) == 2
    assert "go with --distributed" in capsys.readouterr().err
    assert not (tmp_path / "x.msgpack").exists()


def test_distributed_single_process_is_call_safe(monkeypatch):
    import jax

    for var in ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID"):
        monkeypatch.delenv(var, raising=False)
    assert DV.initialize_distributed(num_processes=1) is False  # nothing started
    assert DV.initialize_distributed("localhost:1234", 1, 0) is False
    monkeypatch.setenv("JAX_NUM_PROCESSES", "1")
    assert DV.initialize_distributed() is False
    assert not jax.distributed.is_initialized() and jax.process_count() == 1
    with pytest.raises(ConfigError, match="process id must be in 0..1"):
        DV.initialize_distributed("localhost:1234", 2, 5)
    monkeypatch.setenv("JAX_NUM_PROCESSES", "2")
    with pytest.raises(ConfigError, match="needs the coordinator address"):
        DV.initialize_distributed()
    monkeypatch.setenv("JAX_NUM_PROCESSES", "two")
    with pytest.raises(ConfigError, match="not an integer"):
        DV.initialize_distributed()
