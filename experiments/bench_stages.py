"""Per-frame latency of the post-pose stages, one stream, side by side with the paper's figures.

Each stage is timed alone on one frame of a realistic scene (the default stereo rig, a HUMAR-S
subject, the documented 2D detector model), as the live loop calls it: triangulation of 26
keypoints from 2 views (Pose2Sim gates on), one streaming step of the OpenCap LSTM augmenter, one
warm-started IK solve (8 LM iterations). The stages are not yet fused into one jitted step (that is
``pipeline.py``'s job); the sum is an upper bound of the fused step's latency. The paper (RTX 2070
+ i7-9750H) reports 5.5 ms for triangulation + LSTM and 15 ms for IK, 47.5 ms per frame in all
including 27 ms of RTMPose.

Usage: ``python experiments/bench_stages.py [--quick] [--out results/bench_stages.json]``.
Needs the augmenter weights (``humar augmenter install``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from _bench import machine_info, time_call
from humar_jax import triangulation
from humar_jax.augmenter import net as augmenter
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
    state = augmenter.init_state(aug)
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
        "triangulation (2 views, 26 keypoints)": lambda: triangulation.triangulate(rig, uv, conf, tri_cfg).p_world_m,
        "augmenter streaming step (lower + upper)": lambda: augmenter._step_jit(aug, state, kp, h, m)[1],
        "IK solve_frame (8 LM iterations, warm)": lambda: ik.solve_frame_jit(model, noisy, w, x_prev, cfg).x,
    }
    rows = []
    for name, fn in stages.items():
        t = np.asarray(time_call(fn, reps, secs)) * 1e3
        rows.append({"stage": name, "median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)),
                     "min_ms": float(t.min()), "repeats": int(t.size)})
    total = sum(r["median_ms"] for r in rows)
    print(f"{'stage':44s} {'median ms':>10s} {'p90 ms':>8s}")
    for r in rows:
        print(f"{r['stage']:44s} {r['median_ms']:10.3f} {r['p90_ms']:8.3f}")
    print(f"{'sum of the three (unfused)':44s} {total:10.3f}")
    print("paper (RTX 2070 + i7-9750H): " + ", ".join(f"{k} {v} ms" for k, v in PAPER_MS.items()))
    machine = machine_info("one stream; stages timed separately; medians of repeats on a shared 2-core CPU")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "per-frame stage latency, one stream", "machine": machine, "rows": rows,
                               "sum_median_ms": total, "paper_ms": PAPER_MS}, indent=2) + "\n")
    print(f"wrote {out} ({machine['cpu']}, jax {machine['jax']} on {machine['backend']})")


if __name__ == "__main__":
    main()
