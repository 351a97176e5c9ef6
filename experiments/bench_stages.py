"""Per-frame latency of the post-pose stages, one stream, side by side with the paper's figures.

Each stage is timed alone on one frame of a realistic scene (the default stereo rig, a HUMAR-S
subject, the documented 2D detector model), as the live loop calls it: triangulation of 26
keypoints from 2 views (Pose2Sim gates on), one streaming step of the OpenCap LSTM augmenter, one
warm-started IK solve (8 LM iterations, the arm re-seed 8 more, a 2-iteration polish). The stages
are not yet fused into one jitted step (that is ``pipeline/``'s job); the sum is an upper bound of the fused step's latency. The paper (RTX 2070
+ i7-9750H) reports 5.5 ms for triangulation + LSTM and 15 ms for IK, 47.5 ms per frame in all
including 27 ms of RTMPose.

Two regimes are measured (``experiments/_bench.py``): back-to-back calls (a tight loop) and calls
paced as a camera drives them, one frame every 1/10 s or 1/30 s with the CPU idle in between (the
latency a user sees; it is higher, since caches and clocks go cold between frames). The paced run
also chains the three stages per frame (triangulate -> augmenter step -> IK, unfused) on a moving
scene, with the augmenter state and the IK warm start carried from frame to frame.

Usage: ``python experiments/bench_stages.py [--quick] [--out results/bench_stages.json]``.
Needs the augmenter weights (``humar augmenter install``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from _bench import load_info, machine_info, time_call, time_paced
from humar_jax import triangulation
from humar_jax.augmenter import net as augmenter
from humar_jax.augmenter.stream import _step_jit
from humar_jax.camera import model as cameras
from humar_jax.ik import solve as ik
from humar_jax.body.model import MARKER_NAMES, default_model
from humar_jax.synth import render, sessions

PAPER_MS = {"triangulation + LSTM": 5.5, "inverse kinematics": 15.0, "whole pipeline (incl. 27 ms RTMPose)": 47.5}


def scene(frames: int = 60):
    cfg = sessions.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=20.0, rate_hz=30.0)
    subject = sessions.sample_subjects(cfg, 0)[0]
    trial = render.render_trial(cfg, render.default_config(), subject, 0, sessions.deal_cue_kinds(cfg, 0)[0, 0], 0)
    return subject, {k: v[:frames] if getattr(v, "ndim", 0) and len(v) == len(trial["time_s"]) else v
                     for k, v in trial.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results" / "bench_stages.json"))
    args = ap.parse_args()
    reps, secs = (10, 0.2) if args.quick else (200, 2.0)

    subject, trial = scene()
    rig = cameras.default_stereo_rig()
    f = 30
    uv = jnp.asarray(trial["kp2d_px"][f])  # (V, K, 2)
    conf = jnp.asarray(trial["kp2d_conf"][f])
    tri_cfg = triangulation.TriangulationConfig(min_confidence=0.3, max_reproj_px=15.0, max_spread_m=1.5)

    aug = augmenter.load_augmenter()
    rate_hz = 1.0 / float(np.median(np.diff(trial["time_s"])))  # the scene's camera rate (30 Hz)
    state = augmenter.init_state(aug, rate_hz=rate_hz)  # 2 LSTM sub-steps per 30 Hz frame (trained at 60 Hz)
    kp = jnp.asarray(trial["keypoints_world_m"][f], jnp.float32)
    h, m = float(subject.height_m), float(subject.mass_kg)

    model = default_model(h, m)
    cfg = ik.default_config()
    markers = jnp.asarray(trial["markers_world_m"][f], jnp.float32)
    w = jnp.asarray(ik.opencap_marker_weights())
    x_prev = ik.initial_pose_jit(model, markers, w, cfg).x
    rng = np.random.default_rng(0)
    noisy = markers + jnp.asarray(rng.normal(0, 0.01, markers.shape), jnp.float32)
    assert noisy.shape == (len(MARKER_NAMES), 3)

    stages = {
        "triangulation (2 views, 26 keypoints)": lambda i=0: triangulation.triangulate(rig, uv, conf, tri_cfg).p_world_m,
        f"augmenter step at {rate_hz:g} Hz ({state.substeps} LSTM sub-steps)": lambda i=0: _step_jit(aug, state, kp, h, m)[1],
        "IK solve_frame (warm 8 + arm re-seed 8 + polish 2 LM its)": lambda i=0: ik.solve_frame_jit(model, noisy, w, x_prev, cfg).x,
    }
    load_before = load_info()
    rows = []
    for name, fn in stages.items():
        t = np.asarray(time_call(fn, reps, secs)) * 1e3
        rows.append({"stage": name, "regime": "tight loop", "median_ms": float(np.median(t)),
                     "p90_ms": float(np.percentile(t, 90)), "min_ms": float(t.min()), "repeats": int(t.size)})

    # paced as a camera: each stage alone, then the chain on successive frames of the trial
    n_fr = len(trial["time_s"])
    kp_seq = jnp.asarray(trial["keypoints_world_m"], jnp.float32)
    uv_seq, conf_seq = jnp.asarray(trial["kp2d_px"]), jnp.asarray(trial["kp2d_conf"])
    carry = {"state": state, "x": x_prev}

    def chain(i):
        j = i % n_fr
        tri = triangulation.triangulate(rig, uv_seq[j], conf_seq[j], tri_cfg)
        kp_j = jnp.where(jnp.isfinite(tri.p_world_m), tri.p_world_m, kp_seq[j])  # a failed keypoint: keep the frame going
        carry["state"], mk = augmenter.step(aug, carry["state"], kp_j, h, m)
        carry["x"] = ik.solve_frame_jit(model, mk, w, carry["x"], cfg).x
        return carry["x"]

    paced_fns = dict(stages, **{"chain: triangulation -> augmenter -> IK (unfused)": chain})
    frames_paced = 40 if args.quick else 300
    for rate in (10.0, 30.0):
        for name, fn in paced_fns.items():
            t = np.asarray(time_paced(fn, rate, frames_paced)) * 1e3
            rows.append({"stage": name, "regime": f"paced {rate:g} Hz", "median_ms": float(np.median(t)),
                         "p90_ms": float(np.percentile(t, 90)), "min_ms": float(t.min()), "repeats": int(t.size)})
    load_after = load_info()
    total = sum(r["median_ms"] for r in rows[:3])
    print(f"{'stage':52s} {'regime':>12s} {'median ms':>10s} {'p90 ms':>8s}")
    for r in rows:
        print(f"{r['stage']:52s} {r['regime']:>12s} {r['median_ms']:10.3f} {r['p90_ms']:8.3f}")
    print(f"{'sum of the three stages (tight loop, unfused)':65s} {total:10.3f}")
    print("paper (RTX 2070 + i7-9750H): " + ", ".join(f"{k} {v} ms" for k, v in PAPER_MS.items()))
    print(f"load average before {load_before['loadavg_1m']:.2f}, after {load_after['loadavg_1m']:.2f} "
          f"({load_before['cores_usable']} cores)")
    machine = machine_info("one stream; tight loop and camera-paced (10/30 Hz); medians of repeats")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "per-frame stage latency, one stream", "machine": machine,
                               "load_before": load_before, "load_after": load_after, "rows": rows,
                               "sum_median_ms_tight_loop": total, "paper_ms": PAPER_MS}, indent=2) + "\n")
    print(f"wrote {out} ({machine['cpu']}, jax {machine['jax']} on {machine['backend']})")


if __name__ == "__main__":
    main()
