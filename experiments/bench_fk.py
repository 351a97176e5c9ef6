"""Benchmark: body-model forward kinematics, its Jacobian, and the analytic inverse, on this CPU.

Cases (float32, warm jitted calls on device-resident inputs, blocked until ready; medians of many
repeats because the CPU is shared): FK of one pose; FK over a batch of 64 / 4096 poses (vmap);
the 28-column Jacobian of the 43 markers + 26 keypoints by ``jax.jacfwd`` (what a Gauss-Newton /
LM step needs); ``angles_from_markers`` (ISB frames + Euler decomposition) for 1 and 4096 frames.

Usage: ``python experiments/bench_fk.py [--quick]``; writes ``results/bench_fk.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from _bench import machine_info

from humar_jax.body.fk import forward_kinematics, forward_kinematics_batch, forward_kinematics_jit, standing_root
from humar_jax.body.segment_frames import angles_from_markers_jit
from humar_jax.body.model import default_model


def _time(fn, repeats: int) -> dict:
    jax.block_until_ready(fn())  # compile + warm
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append((time.perf_counter() - t0) * 1e3)
    ts = np.array(ts)
    return {"repeats": repeats, "median_ms": float(np.median(ts)), "min_ms": float(ts.min()),
            "p90_ms": float(np.percentile(ts, 90))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    rep = 100 if args.quick else 1000
    model = default_model()
    rng = np.random.default_rng(0)
    lim = np.asarray(model.q_limits_rad)
    root1 = standing_root(model)
    q1 = jnp.asarray(rng.uniform(lim[:, 0], lim[:, 1]) * 0.5, jnp.float32)

    def fk_flat(x):
        r = forward_kinematics(model, x[:6], x[6:])
        return jnp.concatenate([r.markers_world_m.ravel(), r.keypoints_world_m.ravel()])

    jac = jax.jit(jax.jacfwd(fk_flat))
    x1 = jnp.concatenate([root1, q1])
    rows = [{"case": "fk, 1 pose", "frames": 1, **_time(lambda: forward_kinematics_jit(model, root1, q1), rep)}]
    for n in (64, 4096):
        roots = jnp.tile(root1, (n, 1))
        qs = jnp.asarray(rng.uniform(lim[:, 0], lim[:, 1], (n, 22)) * 0.5, jnp.float32)
        rows.append({"case": f"fk, batch {n}", "frames": n,
                     **_time(lambda: forward_kinematics_batch(model, roots, qs), max(rep // (10 if n > 64 else 1), 20))})
    rows.append({"case": "jacobian (69 points x 3) x 28, jacfwd", "frames": 1, **_time(lambda: jac(x1), rep)})
    mk1 = forward_kinematics_jit(model, root1, q1).markers_world_m
    rows.append({"case": "angles_from_markers, 1 frame", "frames": 1, **_time(lambda: angles_from_markers_jit(mk1, model), rep)})
    mkn = jnp.tile(mk1, (4096, 1, 1))
    rows.append({"case": "angles_from_markers, 4096 frames", "frames": 4096,
                 **_time(lambda: angles_from_markers_jit(mkn, model), max(rep // 10, 20))})
    for r in rows:
        r["median_per_frame_us"] = 1e3 * r["median_ms"] / r["frames"]
    machine = machine_info("CPU shared with other processes while measuring: medians of many repeats")
    print(f"{'case':42s} {'median ms':>10s} {'per frame us':>13s} {'p90 ms':>8s}")
    for r in rows:
        print(f"{r['case']:42s} {r['median_ms']:10.4f} {r['median_per_frame_us']:13.2f} {r['p90_ms']:8.4f}")
    out = Path(__file__).resolve().parents[1] / "results" / "bench_fk.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"benchmark": "body forward kinematics", "dtype": "float32", "machine": machine,
                               "rows": rows}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
