"""Latency and throughput of the fused post-pose step, the stages it fuses, the pose stage and the
whole video -> labels loop, on this machine (CPU or GPU), with the paper's breakdown alongside.

    python experiments/bench_pipeline.py [--quick] [--streams 64 4096] [--no-video] [--out results/bench_pipeline.json]

1. **Per stage and fused, one stream** (a HUMAR-S subject at 30 Hz seen by the default stereo rig,
   subject calibrated on the standing start): triangulation with swap repair and gates, one
   augmenter step (2 LSTM sub-steps at 30 Hz), one warm IK solve, one recogniser window (both
   groups), and the fused step doing all four. Three regimes: a tight loop; paced at 10 and 30 Hz
   with the process idle between frames (as a camera drives it); paced at 30 Hz with a discarded
   "pre-warm" call of the step 3 ms before each frame (the diagnosis of the paced slowdown below).
2. **Idle-gap sweep**: the fused step's latency against the idle time between calls (0.5-100 ms),
   and with the main thread spinning instead of sleeping: what gets cold.
3. **Throughput**: the step vmapped over S streams (``step_streams``), stream-frames per second;
   with ``--stage-streams``, each stage vmapped on its own as well (which stage limits a batch).
4. **Start-up**: a fresh process to its first fused frame and first calibrated frame, with an empty
   persistent compilation cache (cold) and with the cache that run filled (warm).
5. **Video -> labels** (real data): the Pose2Sim demo's cam01 + cam02 videos, BlazePose on both
   views then the fused step, frame by frame (each frame's labels out before the next set is
   taken): frames per second and the split, sequential (one thread) and pipelined (decoding ahead
   in a reader thread, the two views' BlazePose concurrently: what ``humar run`` / ``humar live``
   do), each twice, interleaved.

Writes JSON (machine, load, every row) and prints a table. Needs the augmenter weights and, for 5,
the BlazePose models (``humar pose install``) and ``../shared/data``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import load_info, machine_info, time_call, time_paced  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PAPER_MS = {"pose (RTMPose, GPU)": 27.0, "triangulation + LSTM": 5.5, "inverse kinematics": 15.0,
            "recognition model": 2.77, "whole frame": 47.5}


def scene(rate_hz: float = 30.0, duration_s: float = 30.0):
    """A HUMAR-S subject performing cues, rendered to the default stereo rig's 2D keypoints."""
    from humar_jax.synth import render, sessions

    cfg = sessions.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=duration_s, rate_hz=rate_hz)
    subject = sessions.sample_subjects(cfg, 0)[0]
    trial = render.render_trial(cfg, render.default_config(), subject, 0, sessions.deal_cue_kinds(cfg, 0)[0, 0], 0)
    return subject, trial


def setup(rate_hz: float = 30.0):
    """(params, calibrated state, config, trial, first frame after calibration)."""
    import jax

    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.camera import model as cameras
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline import state as ST
    from humar_jax.recognition import checkpoint

    subject, trial = scene(rate_hz)
    rec = checkpoint.load("default")
    cfg = ST.make_config(rec, rate_hz)
    par = ST.make_params(rec, cameras.default_stereo_rig(), load_augmenter())
    st = ST.init_state(par, cfg, float(subject.height_m), float(subject.mass_kg))
    dt = np.float32(1.0 / rate_hz)
    for t in range(cfg.calibration_frames):
        st, o = FU.step(par, st, trial["kp2d_px"][t], trial["kp2d_conf"][t], dt, config=cfg)
    st, why = FU.calibrate(par, st, cfg)
    if why:
        raise RuntimeError(f"the benchmark scene did not calibrate: {why}")
    jax.block_until_ready(st)
    return par, st, cfg, trial, cfg.calibration_frames


def _row(name, regime, t_s, **kw):
    t = np.asarray(t_s) * 1e3
    return dict(stage=name, regime=regime, p50_ms=float(np.median(t)), p95_ms=float(np.percentile(t, 95)),
                min_ms=float(t.min()), repeats=int(t.size), **kw)


def stage_latency(par, st, cfg, trial, t0, reps, secs, frames_paced) -> list[dict]:
    import jax
    import jax.numpy as jnp

    from humar_jax import consistency as CONS
    from humar_jax.augmenter.stream import _step_jit
    from humar_jax.ik import solve as IK
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline.state import unflatten_params
    from humar_jax.recognition.model import predict_last

    uv, cf = trial["kp2d_px"], trial["kp2d_conf"]
    T = len(uv)
    dt = np.float32(1.0 / cfg.rate_hz)
    tri_step = jax.jit(CONS.stream_step, static_argnames=("lay", "tri_config", "config"))
    carry = dict(s=st)
    _, out = FU.step(par, st, uv[t0], cf[t0], dt, config=cfg)
    kp, mk = out.kp_world_m, out.markers_world_m
    windows = [jnp.asarray(b)[None] for b in st.rec_x]
    rec_params = [unflatten_params(g.params, s) for g, s in zip(par.groups, cfg.groups)]

    def frame(i):
        return t0 + i % (T - t0)

    stages = {
        "triangulation + swap repair + gates": lambda i: tri_step(par.rig, st.tri, uv[frame(i)], cf[frame(i)], dt, lay=cfg.layout,
                                                                  tri_config=cfg.triangulation, config=cfg.consistency)[1].p_world_m,
        "augmenter step (2 LSTM sub-steps)": lambda i: _step_jit(par.aug, st.aug, kp, st.height_m, st.mass_kg)[1],
        "IK (warm 8 + arm re-seed 8 + polish 2)": lambda i: IK.solve_frame_jit(st.body, mk, par.ik_weights, st.x_ik, cfg.ik).x,
        "recogniser, both groups": lambda i: [predict_last(p, s.model, w) for p, s, w in zip(rec_params, cfg.groups, windows)],
    }

    def fused(i):
        carry["s"], o = FU.step(par, carry["s"], uv[frame(i)], cf[frame(i)], dt, config=cfg)
        return o.flags

    stages["fused step (all four, one program)"] = fused
    rows = []
    for name, fn in stages.items():
        rows.append(_row(name, "tight loop", time_call(lambda fn=fn: fn(0), reps, secs)))
    for rate in (10.0, 30.0):
        for name, fn in stages.items():
            rows.append(_row(name, f"paced {rate:g} Hz", time_paced(fn, rate, frames_paced)))

    def prewarmed(i):  # a discarded step 3 ms before the frame warms caches with this very program
        j = frame(i)
        jax.block_until_ready(FU.step(par, carry["s"], uv[j], cf[j], dt, config=cfg)[1].flags)
        time.sleep(0.003)
        t1 = time.perf_counter()
        carry["s"], o = FU.step(par, carry["s"], uv[j], cf[j], dt, config=cfg)
        jax.block_until_ready(o.flags)
        return time.perf_counter() - t1

    period, ts = 1 / 30.0, []
    for i in range(frames_paced):
        t_next = time.perf_counter() + period - 0.004
        ts.append(prewarmed(i))
        time.sleep(max(0.0, t_next - time.perf_counter()))
    rows.append(_row("fused step (all four, one program)", "paced 30 Hz, pre-warmed 3 ms before", ts))
    return rows


def gap_sweep(par, st, cfg, trial, t0, frames) -> list[dict]:
    import jax

    from humar_jax.pipeline import fused as FU

    uv, cf = trial["kp2d_px"], trial["kp2d_conf"]
    T = len(uv)
    dt = np.float32(1.0 / cfg.rate_hz)
    carry = dict(s=st)
    rows = []
    for wait in ("sleep", "spin"):
        for gap_ms in (0.5, 2.0, 5.0, 10.0, 33.3, 100.0):
            ts = []
            for i in range(frames if gap_ms < 100 else frames // 2):
                end = time.perf_counter() + gap_ms / 1e3
                if wait == "sleep":
                    time.sleep(gap_ms / 1e3)
                else:
                    while time.perf_counter() < end:
                        pass
                j = t0 + i % (T - t0)
                t1 = time.perf_counter()
                carry["s"], o = FU.step(par, carry["s"], uv[j], cf[j], dt, config=cfg)
                jax.block_until_ready(o.flags)
                ts.append(time.perf_counter() - t1)
            rows.append(_row("fused step", f"idle {gap_ms:g} ms ({wait})", ts, gap_ms=gap_ms, wait=wait))
    return rows


def throughput(par, st, cfg, trial, t0, streams: list[int], secs: float) -> list[dict]:
    import jax
    import jax.numpy as jnp

    from humar_jax.pipeline import fused as FU

    rows = []
    for S in streams:
        sts = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (S, *np.shape(a))), st)
        uv = jnp.broadcast_to(jnp.asarray(trial["kp2d_px"][t0]), (S, *trial["kp2d_px"].shape[1:]))
        cf = jnp.broadcast_to(jnp.asarray(trial["kp2d_conf"][t0]), (S, *trial["kp2d_conf"].shape[1:]))
        dt = jnp.float32(1.0 / cfg.rate_hz)
        carry = dict(s=sts)

        def call():
            carry["s"], o = FU.step_streams(par, carry["s"], uv, cf, dt, config=cfg)
            return o.flags

        t_c = time.perf_counter()
        jax.block_until_ready(call())
        compile_s = time.perf_counter() - t_c
        ts = np.asarray(time_call(call, 5, secs, 200))
        rows.append(dict(streams=S, p50_ms_per_call=float(np.median(ts) * 1e3),
                         stream_frames_per_s=float(S / np.median(ts)), first_call_s=compile_s, repeats=int(ts.size)))
    return rows


def stage_throughput(par, st, cfg, trial, t0, streams: list[int], secs: float) -> list[dict]:
    """Each stage of the fused step vmapped over S streams on its own (what limits the batch)."""
    import jax
    import jax.numpy as jnp

    from humar_jax import consistency as CONS
    from humar_jax.augmenter.stream import _step_jit
    from humar_jax.ik import solve as IK
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline.state import unflatten_params
    from humar_jax.recognition.model import predict_last

    dt = np.float32(1.0 / cfg.rate_hz)
    uv1, cf1 = trial["kp2d_px"][t0], trial["kp2d_conf"][t0]
    _, out = FU.step(par, st, uv1, cf1, dt, config=cfg)
    rec_params = [unflatten_params(g.params, s) for g, s in zip(par.groups, cfg.groups)]
    tri = jax.jit(jax.vmap(lambda s, u, c: CONS.stream_step(par.rig, s, u, c, dt, lay=cfg.layout, tri_config=cfg.triangulation,
                                                            config=cfg.consistency)[1].p_world_m))
    aug = jax.jit(jax.vmap(lambda s, k: _step_jit(par.aug, s, k, st.height_m, st.mass_kg)[1]))
    ik = jax.jit(jax.vmap(lambda b, m, x: IK.solve_frame_jit(b, m, par.ik_weights, x, cfg.ik).x))
    rec = jax.jit(jax.vmap(lambda *ws: [predict_last(p, s.model, w[None]) for p, s, w in zip(rec_params, cfg.groups, ws)]))
    rows = []
    for S in streams:
        b = lambda a: jnp.broadcast_to(jnp.asarray(a), (S, *np.shape(a)))  # noqa: E731
        bt = lambda t: jax.tree.map(b, t)  # noqa: E731
        cases = {
            "triangulation + swap repair + gates": (tri, (bt(st.tri), b(uv1), b(cf1))),
            "augmenter step (2 LSTM sub-steps)": (aug, (bt(st.aug), b(out.kp_world_m))),
            "IK (warm 8 + arm re-seed 8 + polish 2)": (ik, (bt(st.body), b(out.markers_world_m), b(st.x_ik))),
            "recogniser, both groups": (rec, tuple(b(w) for w in st.rec_x)),
        }
        for name, (fn, a) in cases.items():
            t_c = time.perf_counter()
            jax.block_until_ready(fn(*a))
            compile_s = time.perf_counter() - t_c
            ts = np.asarray(time_call(lambda fn=fn, a=a: fn(*a), 5, secs, 200))
            rows.append(dict(stage=name, streams=S, p50_ms_per_call=float(np.median(ts) * 1e3),
                             stream_frames_per_s=float(S / np.median(ts)), first_call_s=compile_s, repeats=int(ts.size)))
            print(f"{S:6d} streams, {name}: {rows[-1]['stream_frames_per_s']:,.0f} stream-frames/s", flush=True)
    return rows


_STARTUP = r"""
import os, sys, time
t0 = float(sys.argv[1])
import numpy as np
sys.path.insert(0, sys.argv[2])
from bench_pipeline import scene
import jax
from humar_jax.augmenter.net import load_augmenter
from humar_jax.camera import model as cameras
from humar_jax.pipeline import fused as FU, state as ST
from humar_jax.recognition import checkpoint
subject, trial = scene(30.0, 12.0)
rec = checkpoint.load("default")
cfg = ST.make_config(rec, 30.0)
par = ST.make_params(rec, cameras.default_stereo_rig(), load_augmenter())
st = ST.init_state(par, cfg, float(subject.height_m), float(subject.mass_kg))
dt = np.float32(1 / 30)
st, o = FU.step(par, st, trial["kp2d_px"][0], trial["kp2d_conf"][0], dt, config=cfg)
jax.block_until_ready(o.flags)
first = time.time() - t0
for t in range(1, cfg.calibration_frames):
    st, o = FU.step(par, st, trial["kp2d_px"][t], trial["kp2d_conf"][t], dt, config=cfg)
c0 = time.time()
st, why = FU.calibrate(par, st, cfg)
st, o = FU.step(par, st, trial["kp2d_px"][cfg.calibration_frames], trial["kp2d_conf"][cfg.calibration_frames], dt, config=cfg)
jax.block_until_ready(o.flags)
print(first, time.time() - t0, time.time() - c0, why == "")
"""


def startup(cache_dir: Path) -> list[dict]:
    import shutil

    shutil.rmtree(cache_dir, ignore_errors=True)
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(cache_dir), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0.5")
    rows = []
    for kind in ("cold (empty compilation cache)", "warm (persistent cache)"):
        p = subprocess.run([sys.executable, "-c", _STARTUP, repr(time.time()), str(Path(__file__).parent)], env=env,
                           capture_output=True, text=True, check=True)
        first, calibrated, calib_s, ok = p.stdout.split()
        rows.append(dict(start=kind, first_frame_s=float(first), first_calibrated_frame_s=float(calibrated),
                         calibration_s=float(calib_s), calibrated=ok == "True"))
    return rows


def video_to_labels(frames: int, pipelined: bool) -> dict:
    """cam01 + cam02 of the Pose2Sim demo: BlazePose on both views, then the fused step, frame by frame
    (outputs complete before the next frame set). ``pipelined``: the videos decoded ahead by a reader
    thread (:func:`humar_jax.pose.video.prefetch`) and the two views' BlazePose run concurrently
    (``PoseEstimator(parallel=True)``, what ``humar run`` and ``humar live`` use); else everything in
    one thread, one step after the other."""
    import jax

    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.camera.io import read_calibration_world
    from humar_jax.paths import shared_data_dir
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline import state as ST
    from humar_jax.pose.estimate import PoseEstimator
    from humar_jax.pose.video import VideoSet, prefetch
    from humar_jax.recognition import checkpoint

    demo = shared_data_dir() / "pose2sim_demo"
    trial = demo / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    rig, _ = read_calibration_world(demo / "S00_Calibration" / "Calib_qualisys.toml")
    rig = rig.subset("0,1", min_cameras=2)
    videos = VideoSet([trial / "videos" / f"cam0{c}.mp4" for c in (1, 2)])
    rec = checkpoint.load("default")
    cfg = ST.make_config(rec, 60.0, calibration_s=0.5)
    par = ST.make_params(rec, rig, load_augmenter())
    st = ST.init_state(par, cfg, 1.72, 70.0)
    est = PoseEstimator("blazepose", 2, parallel=pipelined)
    dt = np.float32(1 / 60)
    t_read, t_pose, t_step, t_all = [], [], [], []
    calib_s = None
    it = prefetch(videos.frames(frames)) if pipelined else videos.frames(frames)
    t_first = None
    while True:
        a = time.perf_counter()
        try:
            i, _, images = next(it)
        except StopIteration:
            break
        b = time.perf_counter()
        xy, conf = est(images)
        c = time.perf_counter()
        uv = np.where((conf > 0)[..., None], xy, np.nan).astype(np.float32)
        st, o = FU.step(par, st, uv, conf.astype(np.float32), dt, config=cfg)
        jax.block_until_ready(o.flags)
        d = time.perf_counter()
        if i == cfg.calibration_frames - 1:
            st, why = FU.calibrate(par, st, cfg)
            calib_s = time.perf_counter() - d
        elif i > cfg.calibration_frames + 2:  # after the first frames' compilation and the calibration
            t_first = a if t_first is None else t_first
            t_read.append(b - a), t_pose.append(c - b), t_step.append(d - c), t_all.append(d - a)
    wall = time.perf_counter() - t_first
    videos.close()
    est.close()
    med = lambda x: float(np.median(x) * 1e3)  # noqa: E731
    note = ("pipelined: decode ahead in a reader thread, the two views' BlazePose in two threads, then the fused "
            "step; read_ms = waiting for the reader" if pipelined else
            "sequential in one thread: decode, BlazePose x2, fused step")
    return dict(views=2, pipelined=pipelined, frames_timed=len(t_all), read_ms=med(t_read),
                pose_ms_two_views=med(t_pose), fused_step_ms=med(t_step), frame_ms=med(t_all),
                fps=float(1.0 / np.median(t_all)), fps_mean=float(len(t_all) / wall),
                calibration_s=calib_s, note=note)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--streams", type=int, nargs="+", default=[64, 4096])
    ap.add_argument("--stage-streams", type=int, nargs="*", default=[],
                    help="also time each stage vmapped over these stream counts (3b; none by default)")
    ap.add_argument("--throughput-only", action="store_true", help="skip the latency sections (1, 2)")
    ap.add_argument("--no-video", action="store_true", help="skip the real-video loop (5)")
    ap.add_argument("--no-startup", action="store_true", help="skip the start-up runs (4)")
    ap.add_argument("--video-frames", type=int, default=100, help="frame sets per real-video run (5)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench_pipeline.json"))
    args = ap.parse_args()
    reps, secs, paced = (20, 0.3, 30) if args.quick else (300, 3.0, 200)
    load_before = load_info()
    par, st, cfg, trial, t0 = setup()
    res = dict(benchmark="fused post-pose step", machine=machine_info("bench_pipeline"), load_before=load_before,
               paper_ms=PAPER_MS)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def save():  # after every section, so that a run stopped part-way keeps what it measured
        tmp = out.with_name(out.name + ".part")
        tmp.write_text(json.dumps(res, indent=1) + "\n")
        tmp.replace(out)

    res["latency"], res["idle_gaps"] = [], []
    if not args.throughput_only:
        res["latency"] = stage_latency(par, st, cfg, trial, t0, reps, secs, paced)
        save()
        res["idle_gaps"] = gap_sweep(par, st, cfg, trial, t0, paced // 2)
        save()
    res["throughput"] = []
    for S in args.streams:
        res["throughput"] += throughput(par, st, cfg, trial, t0, [S], secs)
        r = res["throughput"][-1]
        print(f"{S:6d} streams: {r['stream_frames_per_s']:,.0f} stream-frames/s", flush=True)
        save()
    if args.stage_streams:
        res["stage_throughput"] = stage_throughput(par, st, cfg, trial, t0, args.stage_streams, secs)
        save()
    if not args.no_startup:
        res["startup"] = startup(Path("/tmp") / f"humar-bench-cache-{os.getpid()}")
        save()
    if not args.no_video:
        res["video_to_labels"] = [video_to_labels(args.video_frames, p) for p in (False, True, False, True)]
        save()
    res["load_after"] = load_info()
    print(f"{'stage':40s} {'regime':>38s} {'p50 ms':>8s} {'p95 ms':>8s}")
    for r in res["latency"] + res["idle_gaps"]:
        print(f"{r['stage']:40s} {r['regime']:>38s} {r['p50_ms']:8.3f} {r['p95_ms']:8.3f}")
    for r in res["throughput"]:
        print(f"{r['streams']:6d} streams: {r['p50_ms_per_call']:.2f} ms per step, {r['stream_frames_per_s']:,.0f} "
              f"stream-frames/s (first call {r['first_call_s']:.1f} s)")
    for r in res.get("startup", []):
        print(f"start-up, {r['start']}: first frame {r['first_frame_s']:.1f} s, first calibrated frame "
              f"{r['first_calibrated_frame_s']:.1f} s")
    for v in res.get("video_to_labels", []):
        print(f"video -> labels, 2 views, {'pipelined ' if v['pipelined'] else 'sequential'}: {v['fps']:.1f} frames/s "
              f"(median frame; mean {v['fps_mean']:.1f}) ({v['frame_ms']:.1f} ms: read {v['read_ms']:.1f}, "
              f"BlazePose x2 {v['pose_ms_two_views']:.1f}, fused step {v['fused_step_ms']:.2f})")
    print("paper (RTX 2070 + i7-9750H): " + ", ".join(f"{k} {v} ms" for k, v in PAPER_MS.items()))
    print(f"load average before {load_before['loadavg_1m']:.2f}, after {res['load_after']['loadavg_1m']:.2f}; "
          f"{res['machine']['cpu']}, {res['machine']['device']}")
    save()
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
