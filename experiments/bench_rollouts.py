"""Benchmark: batched drawing rollouts (controller + physics), world-steps per second, C MuJoCo and MJX.

Each world runs the closed-loop drawing controller at every 2 ms step: PEN_DOWN, then RIGHT after
0.6 s (so the pen touches down and slides: contact is active for most steps). The C backend is C
MuJoCo with one ``MjData`` per world and the control law jitted over the worlds once per step
(:mod:`humar_jax.robot.rollouts`); the MJX backend is ``jit(vmap(scan))`` of ``mujoco.mjx``. Each
case is timed after a warm-up call of the same shapes (so no compile is counted; the MJX compile
time is recorded apart), ``steps`` steps per world (fewer for big C batches, to fit
``--budget-s``).

Usage::

    python experiments/bench_rollouts.py                          # C: 1, 1024, 16384 worlds; MJX: 1, 4, 16
    python experiments/bench_rollouts.py --backend mjx --worlds 1 1024 16384 --out results/gpu_h100/bench_rollouts_gpu.json

Prints a table; writes ``results/bench_rollouts.json`` (with the CPU model and load).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from importlib.metadata import version
from pathlib import Path

if tuple(int(x) for x in version("jaxlib").split(".")[:2]) < (0, 11):
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")  # MJX on CPU (see tests/conftest.py)

import numpy as np  # noqa: E402
from _bench import load_info, machine_info  # noqa: E402

from humar_jax.robot import commands as C  # noqa: E402
from humar_jax.robot import rollouts, scene  # noqa: E402


def _commands(W: int, steps: int) -> np.ndarray:
    F = max(1, -(-steps // 50))
    c = np.zeros((W, max(F, 7)), np.int32)
    c[:, 0], c[:, 6] = C.Command.PEN_DOWN, C.Command.RIGHT
    return c


def bench(backend: str, W: int, steps: int, setup) -> dict:
    c = _commands(W, steps)
    t0 = time.perf_counter()
    rollouts.rollout(c, backend, steps=steps, setup=setup)  # warm-up (compile for MJX)
    first_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = rollouts.rollout(c, backend, steps=steps, setup=setup)
    wall = time.perf_counter() - t0
    return {"backend": backend, "worlds": W, "steps": steps, "wall_s": wall, "world_steps_per_s": W * steps / wall,
            "first_call_s": first_s, "contact_fraction": float(r.in_contact.mean()),
            "finite": bool(np.isfinite(r.qpos).all())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=["c", "mjx", "both"], default="both")
    ap.add_argument("--worlds", type=int, nargs="+", help="world counts (default C: 1 1024 16384; MJX: 1 4 16)")
    ap.add_argument("--steps", type=int, default=500, help="physics steps per world (2 ms each)")
    ap.add_argument("--budget-s", type=float, default=120.0, help="C backend: shrink steps so a case fits this")
    ap.add_argument("--out", default="results/bench_rollouts.json")
    args = ap.parse_args()
    model = scene.load_model()
    setup = rollouts.prepare(model, config=rollouts.RolloutConfig(record_every_steps=10))
    backends = ["c", "mjx"] if args.backend == "both" else [args.backend]
    load0, rows = load_info(), []
    for be in backends:
        worlds = args.worlds or ([1, 1024, 16384] if be == "c" else [1, 4, 16])
        rate = None
        for W in worlds:
            steps = args.steps
            if be == "c" and rate is not None:  # estimated from the previous case (the C cost is linear in W)
                steps = int(min(steps, max(20, args.budget_s / 2 * rate / W)))
            steps -= steps % 10
            row = bench(be, W, steps, setup)
            rate = row["world_steps_per_s"]
            row["note"] = "" if steps == args.steps else f"steps cut to {steps} to fit the {args.budget_s:.0f} s budget"
            rows.append(row)
            print(f"{be:>4} {W:>6} worlds x {steps:>4} steps: {row['world_steps_per_s']:>10.0f} world-steps/s "
                  f"(wall {row['wall_s']:.1f} s, first call {row['first_call_s']:.1f} s, "
                  f"contact {row['contact_fraction']:.2f}) {row['note']}", flush=True)
    out = {"machine": machine_info("drawing rollouts: controller + physics per 2 ms step"), "load_before": load0,
           "load_after": load_info(), "model_timestep_s": float(model.opt.timestep), "rows": rows}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"{'backend':>7} {'worlds':>7} {'steps':>6} {'world-steps/s':>14} {'x real time/world':>18}")
    for r in rows:
        rt = r["world_steps_per_s"] * out["model_timestep_s"] / r["worlds"]
        print(f"{r['backend']:>7} {r['worlds']:>7} {r['steps']:>6} {r['world_steps_per_s']:>14.0f} {rt:>18.2f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
