"""Run by tests/test_sharding.py in a subprocess whose XLA_FLAGS give the CPU 8 host devices (set
before JAX loads; the rest of the suite runs on one device in its own process). One part per call:

    python tests/sharding_worker.py {train,fused,mjx} OUT.npz

Each part runs the same work on one device and sharded over a ``"data"`` mesh, and saves the
results and what the arrays' shardings were; the test compares them. Nothing is asserted here
except that the process sees the 8 devices it was promised.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

N_DEVICES = 8
#: The fused pipeline's mesh (3 streams padded to 4; 8 would run 8 streams' work on the 2 cores).
FUSED_DEVICES = 2


def _shards(a) -> dict:
    """What a test needs to know about an array's placement."""
    sh = a.sharding
    return dict(n_shards=len(a.addressable_shards), replicated=bool(sh.is_fully_replicated),
                spec=str(getattr(sh, "spec", "")), shard_shape=list(a.addressable_shards[0].data.shape),
                shape=list(a.shape))


def _cache():
    """The suite's opt-in persistent cache (tests/conftest.py), in a folder of its own: entries
    compiled with 8 host devices are not told apart from one-device ones by JAX's cache key."""
    base = os.environ.get("HUMAR_JAX_CACHE", "")
    if not base:
        return
    cache = Path(base).with_name(Path(base).name + f"-{N_DEVICES}-devices")
    cache.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)


def part_train(tmp: Path) -> tuple[dict, dict]:
    from humar_jax.errors import ConfigError
    from humar_jax.pipeline.recognition_data import load_splits
    from humar_jax.recognition import train as TR
    from humar_jax.recognition.data import Normaliser
    from humar_jax.recognition.model import ModelConfig
    from humar_jax.synth.files import write_dataset
    from humar_jax.synth.render import RenderConfig
    from humar_jax.synth.sessions import SessionConfig

    write_dataset(tmp / "ds", SessionConfig(num_subjects=2, trials_per_subject=4, trial_duration_s=40.0, rate_hz=10.0),
                  RenderConfig(), seed=5, progress=False)
    splits = load_splits(tmp / "ds", "angles-true", 10, "sequence", progress=False)
    tr, va, te = (splits.frames[("lower", s)] for s in ("train", "val", "test"))
    norm = Normaliser.fit(tr.x, tr.valid)
    tr, va, te = tr.normalised(norm), va.normalised(norm), te.normalised(norm)
    g = splits.spec.group("lower")
    mcfg = ModelConfig(variant="sar", window=10, num_inputs=tr.x.shape[1], num_classes=g.num_classes, d_model=32,
                       num_layers=2, mlp_dim=64, head_dim=64, dropout=0.1)
    # noise: the augmentation's random draws (and dropout's) must not depend on the sharding
    cfg = TR.TrainConfig(epochs=3, batch_size=64, learning_rate=3e-3, seed=0, patience=0, stride=2, noise=0.05)
    arrays, info = {}, {}
    epoch_on = TR._epoch_on

    def spy_epoch_on(mesh):  # what the sharded epoch gets and compiles to (first call per mesh)
        fn = epoch_on(mesh)

        def call(*args, **kw):
            n = mesh.devices.size
            info[f"sharded_epochs_{n}"] = info.get(f"sharded_epochs_{n}", 0) + 1
            if f"batches_placement_{n}" not in info:
                info[f"batches_placement_{n}"] = _shards(args[3])
                info[f"frames_placement_{n}"] = _shards(args[4])
                hlo = fn.lower(*args, **kw).compile().as_text()
                S, B = args[3].shape
                info[f"hlo_all_reduce_{n}"] = "all-reduce" in hlo
                info[f"hlo_local_batch_{n}"] = f"s32[{S},{B // n}]" in hlo
                info[f"hlo_global_batch_{n}"] = f"s32[{S},{B}]" in hlo
            return fn(*args, **kw)

        return call

    TR._epoch_on = spy_epoch_on
    for n in (1, 2, N_DEVICES):
        t0 = time.perf_counter()
        best, hist, state = TR.train_group(tr, va, mcfg, cfg, progress=False, devices=n)
        info[f"seconds_{n}"] = time.perf_counter() - t0
        for k in ("loss", "val_acc", "val_loss"):
            arrays[f"{k}_{n}"] = np.asarray(hist[k])
        leaves = jax.tree.leaves(state["params"])
        arrays[f"params_{n}"] = np.concatenate([np.asarray(a).ravel() for a in leaves])
        arrays[f"test_probs_best_{n}"] = TR.online_probs(best, mcfg, te, devices=n)
        arrays[f"test_probs_last_{n}"] = TR.online_probs(state["params"], mcfg, te, devices=n)
        info[f"params_placement_{n}"] = _shards(leaves[0])
    # refusals
    refusals = {}
    for name, kw in (("indivisible", dict(devices=N_DEVICES, cfg=cfg.__class__(**{**cfg.__dict__, "batch_size": 60}))),
                     ("too_many", dict(devices=N_DEVICES + 1, cfg=cfg))):
        try:
            TR.train_group(tr, va, mcfg, kw["cfg"], progress=False, devices=kw["devices"])
            refusals[name] = ""
        except ConfigError as exc:
            refusals[name] = str(exc)
    info["refusals"] = refusals
    # `humar train --devices N` sets the default the drivers' train_group(devices=None) picks up
    from humar_jax import devices as DV

    before = info[f"sharded_epochs_{N_DEVICES}"]
    with DV.default_devices(N_DEVICES):
        _, hist, _ = TR.train_group(tr, va, mcfg, cfg, progress=False)
    info["default_devices_sharded_epochs"] = info[f"sharded_epochs_{N_DEVICES}"] - before
    arrays["loss_default"] = np.asarray(hist["loss"])
    # the command refuses a batch that does not split, before any work
    import contextlib
    import io

    from humar_jax.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        info["cli_refusal_rc"] = main(["train", "--data", str(tmp / "ds"), "--out", str(tmp / "ck.msgpack"),
                                       "--devices", "8", "--batch", "60"])
    info["cli_refusal_written"] = (tmp / "ck.msgpack").exists()
    info["cli_stderr"] = err.getvalue()[-2000:]
    return arrays, info


def part_fused(tmp: Path) -> tuple[dict, dict]:
    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.augmenter.weights import default_weights_dir
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline import state as ST
    from humar_jax.recognition import checkpoint
    from humar_jax.synth import sessions
    from humar_jax.synth.files import SynthDataset, write_dataset
    from humar_jax.synth.render import RenderConfig

    write_dataset(tmp / "ds", sessions.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=20.0,
                                                     rate_hz=10.0), RenderConfig(), seed=11, progress=False)
    ds = SynthDataset(tmp / "ds")
    rec = checkpoint.load("default")
    cfg, par = ST.make_config(rec, ds.rate_hz), ST.make_params(rec, ds.rig(), load_augmenter(default_weights_dir()))
    subj, tr = ds.subject(1), ds.trial(1, 1)
    rng = np.random.default_rng(0)
    S = 3  # not a multiple of FUSED_DEVICES: padded streams
    uv = np.stack([tr["kp2d_px"]] + [tr["kp2d_px"] + rng.normal(0, 1.0, tr["kp2d_px"].shape).astype(np.float32)
                                     for _ in range(S - 1)])
    cf = np.stack([tr["kp2d_conf"]] * S)
    h, m = subj["height_m"], subj["mass_kg"]
    st = ST.stack_states([ST.init_state(par, cfg, h, m) for _ in range(S)])
    arrays, info = {}, {}
    scan = FU._scan

    def spy_scan(params, state, *xs, **kw):  # the sharded scans' inputs and outputs
        out = scan(params, state, *xs, **kw)
        if not hasattr(xs[0], "sharding"):  # one device: NumPy chunks
            return out
        n = len(xs[0].sharding.device_set)
        info.setdefault(f"scan_in_placement_{n}", _shards(xs[0]))
        info.setdefault(f"scan_state_placement_{n}", _shards(out[0].x_ik))
        info.setdefault(f"scan_out_placement_{n}", _shards(out[1].kp_world_m))
        return out

    FU._scan = spy_scan
    for n in (None, FUSED_DEVICES):
        t0 = time.perf_counter()
        out, windows = FU.run_streams(par, st, uv, cf, tr["time_s"], cfg, devices=n)
        info[f"seconds_{n or 1}"] = time.perf_counter() - t0
        info[f"windows_{n or 1}"] = [list(map(int, w)) if not isinstance(w, str) else w for w in windows]
        for k in ("kp_world_m", "markers_world_m", "ik_rms_m", "q_rad", "frame_label", "label", "flags"):
            arrays[f"{k}_{n or 1}"] = np.asarray(getattr(out, k))
        arrays[f"probs0_{n or 1}"] = np.asarray(out.probs[0])
    # the live-style step of the same 3 streams on 2 devices vs the first frame of the (already
    # compiled) unsharded scan from the same start
    uv_tm, cf_tm = np.moveaxis(uv, 1, 0), np.moveaxis(cf, 1, 0)
    dt = FU._dt(tr["time_s"])
    FU._scan = scan
    _, o1 = FU.scan_frames(par, st, uv_tm[:1], cf_tm[:1], dt[:1], cfg, batched=True)
    new, o2 = FU.step_streams(par, st, uv[:, 0], cf[:, 0], dt[0], cfg, devices=FUSED_DEVICES)
    info["step_state_shape"] = list(new.x_ik.shape)
    for k in ("kp_world_m", "markers_world_m", "flags"):
        arrays[f"step_{k}_1"] = np.asarray(getattr(o1, k))[0]
        arrays[f"step_{k}_{FUSED_DEVICES}"] = np.asarray(getattr(o2, k))
    return arrays, info


def part_mjx(tmp: Path) -> tuple[dict, dict]:
    from humar_jax.errors import ConfigError
    from humar_jax.robot import commands as C
    from humar_jax.robot import rollouts

    K = C.Command
    W, F = 3, 2  # 3 worlds (padded to 8 on 8 devices), 100 steps of 2 ms
    c = np.zeros((W, F), np.int32)
    c[:, 0] = K.PEN_DOWN
    c[1, 1], c[2, 1] = K.RIGHT, K.PEN_UP
    setup = rollouts.prepare()
    arrays, info = {}, {}
    worlds = rollouts._mjx_worlds

    def spy_worlds(*args, **kw):
        out = worlds(*args, **kw)
        n = len(args[4].sharding.device_set)
        info[f"commands_placement_{n}"] = _shards(args[4])
        info[f"model_placement_{n}"] = _shards(jax.tree.leaves(args[0])[0])
        info[f"tip_placement_{n}"] = _shards(out[0])
        return out

    rollouts._mjx_worlds = spy_worlds
    for n in (None, N_DEVICES):
        t0 = time.perf_counter()
        r = rollouts.rollout(c, "mjx", setup=setup, steps=100, devices=n)
        info[f"seconds_{n or 1}"] = time.perf_counter() - t0
        for k in ("p_board_tip_m", "qpos", "qvel", "mode", "wiped"):
            arrays[f"{k}_{n or 1}"] = np.asarray(getattr(r, k))
    try:
        rollouts.rollout(c, "c", setup=setup, steps=100, devices=2)
        info["c_refusal"] = ""
    except ConfigError as exc:
        info["c_refusal"] = str(exc)
    return arrays, info


def main(argv: list[str]) -> int:
    part, out = argv
    if len(jax.devices()) != N_DEVICES:
        raise SystemExit(f"expected {N_DEVICES} CPU devices (XLA_FLAGS), got {jax.devices()}")
    _cache()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        arrays, info = {"train": part_train, "fused": part_fused, "mjx": part_mjx}[part](Path(tmp))
        info["part_seconds"] = time.perf_counter() - t0
    np.savez(out, info=np.asarray(json.dumps(info)), **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
