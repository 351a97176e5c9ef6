"""Benchmark: triangulation time per frame on this CPU (26 keypoints; 2 and 4 views).

Cases: batch of 1, 64 and 4096 frames; view exclusion off / on (15 px, Pose2Sim's default; with two
views and ``min_views=2`` there is no subset to fall back to, so "on" only applies the threshold);
Gauss-Newton refinement 0 or 3 steps. Every timing is the median over many repeats of one warm
(compiled) call of :func:`humar_jax.triangulation.triangulate` on device-resident inputs, blocked
until ready. The CPU is shared with other processes, hence medians (and the min and p90 are kept).

Usage: ``python experiments/bench_triangulation.py [--quick]``; writes ``results/bench_triangulation.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from _bench import machine_info, time_call
from humar_jax.camera import model as cameras
from humar_jax.triangulation import TriangulationConfig, triangulate

K_POINTS = 26
PAPER_MS = 5.5  # paper: triangulation + LSTM augmenter per frame


def make_rig(n_views: int) -> cameras.CameraRig:
    if n_views == 2:
        return cameras.default_stereo_rig()
    K = cameras.intrinsic_matrix(1024.0, 1024.0, 959.5, 539.5)
    cams = [cameras.look_at_camera((3.0 * np.sin(a), -3.0 * np.cos(a), 1.3), (0, 0, 1.0), K, name=f"cam_{i + 1:02d}")
            for i, a in enumerate(np.linspace(-1.2, 1.2, n_views))]
    return cameras.stack_cameras(cams)


def make_inputs(rig, frames: int, rng):
    p = rng.normal(size=(frames, K_POINTS, 3)) * [0.25, 0.15, 0.45] + [0.0, 0.0, 1.0]
    uv, _ = cameras.project(rig, jnp.asarray(p, jnp.float32))
    uv = np.swapaxes(np.asarray(uv), -3, -2) + rng.normal(scale=1.5, size=(frames, rig.num_views, K_POINTS, 2))
    uv[:, 0, ::7] += 60.0  # some outliers, so exclusion has work to do
    conf = rng.uniform(0.4, 1.0, size=uv.shape[:-1])
    return jnp.asarray(uv, jnp.float32), jnp.asarray(conf, jnp.float32)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results" / "bench_triangulation.json"))
    args = ap.parse_args()
    min_rep, min_s = (5, 0.2) if args.quick else (30, 1.5)
    rng = np.random.default_rng(0)
    rows = []
    for n_views in (2, 4):
        rig = make_rig(n_views)
        for frames in (1, 64, 4096):
            uv, conf = make_inputs(rig, frames, rng)
            for exclusion in (False, True):
                for refine in (0, 3):
                    cfg = TriangulationConfig(min_confidence=0.3, max_reproj_px=15.0 if exclusion else float("inf"),
                                              min_views=2, refine_steps=refine)
                    times = time_call(lambda: triangulate(rig, uv, conf, cfg), min_rep, min_s)
                    t = np.asarray(times)
                    row = dict(views=n_views, frames=frames, exclusion=exclusion, refine_steps=refine,
                               repeats=len(times), median_call_ms=1e3 * float(np.median(t)),
                               min_call_ms=1e3 * float(t.min()), p90_call_ms=1e3 * float(np.percentile(t, 90)),
                               median_per_frame_ms=1e3 * float(np.median(t)) / frames)
                    rows.append(row)
                    print(f"V={n_views} frames={frames:5d} excl={'on ' if exclusion else 'off'} GN={refine}  "
                          f"call {row['median_call_ms']:9.3f} ms  per frame {row['median_per_frame_ms']:8.4f} ms  "
                          f"(n={len(times)})", flush=True)
    machine = machine_info("CPU shared with other processes while measuring: medians of many repeats")
    result = dict(benchmark="triangulation", keypoints=K_POINTS, dtype="float32", paper_reference_ms=PAPER_MS,
                  paper_reference_what="triangulation + LSTM marker augmentation per frame", machine=machine,
                  rows=rows)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print("\n| views | frames | exclusion | GN | median per call ms | median per frame ms |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['views']} | {r['frames']} | {'on' if r['exclusion'] else 'off'} | {r['refine_steps']} | "
              f"{r['median_call_ms']:.3f} | {r['median_per_frame_ms']:.4f} |")
    print(f"\nwrote {args.out}; machine: {machine['platform']}, {machine['cores']} CPUs, jax {machine['jax']}")


if __name__ == "__main__":
    main()
