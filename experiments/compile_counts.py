"""How many XLA compilations sequences of many lengths cost: ``augment_sequence``,
``augment_windowed`` and the augmenter's training validation, each over 17 different lengths.

A compilation is counted as one ``/jax/core/compile/jaxpr_to_mlir_module_duration`` event (one
lowering of a new executable; it fires whether or not the persistent cache then holds the binary,
and also for the small eager operations a wrapper runs). The script only calls public functions,
so it measures the code before and after a change alike::

    python experiments/compile_counts.py --out results/compile_counts.json
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from pathlib import Path

import jax
import jax.monitoring
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import machine_info  # noqa: E402

from humar_jax.augmenter import net as A  # noqa: E402
from humar_jax.augmenter import train as T  # noqa: E402
from humar_jax.io.trc import read_trc_world  # noqa: E402
from humar_jax.paths import shared_data_dir  # noqa: E402

LENGTHS = (5, 9, 17, 23, 31, 40, 47, 58, 64, 77, 90, 101, 128, 150, 199, 257, 300)
_EVENTS = {"n": 0}


def _listener(event: str, duration_s: float, **_kw) -> None:
    if event == "/jax/core/compile/jaxpr_to_mlir_module_duration":
        _EVENTS["n"] += 1


def _count(fn) -> int:
    n0 = _EVENTS["n"]
    fn()
    return _EVENTS["n"] - n0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/compile_counts.json")
    ap.add_argument("--label", default="", help="e.g. 'before' / 'after', stored in the JSON")
    args = ap.parse_args()
    jax.monitoring.register_event_duration_secs_listener(_listener)
    aug = A.load_augmenter()
    trc, p, _ = read_trc_world(shared_data_dir() / "opencap_walk/walk.trc")
    kp = A.halpe26_from_named(trc.names, p, aug.parts).astype(np.float32)
    kp_long = np.concatenate([kp, kp[::-1]])  # 444 frames, continuous at the seam
    h, m = 1.86, 83.0
    A.augment_sequence(aug, kp_long[:3], h, m)  # warm-up: first-call set-up is not per length
    A.augment_windowed(aug, kp_long[:3], h, m, window=30)
    rows = []

    def over_lengths(name, call):
        per = [_count(lambda n=n: call(n)) for n in LENGTHS]
        rows.append({"function": name, "lengths": len(LENGTHS), "compiles": int(sum(per)), "per_length": per})

    over_lengths("augment_sequence", lambda n: np.asarray(A.augment_sequence(aug, kp_long[:n], h, m)))
    over_lengths("augment_windowed (30)", lambda n: np.asarray(A.augment_windowed(aug, kp_long[:n], h, m, window=30)))
    # training validation: one trial of n frames, its last 20 % validated (17 distinct lengths);
    # the first call also compiles the (fixed-shape) training step, so it is excluded
    walk = shared_data_dir() / "opencap_walk/walk.trc"
    pairs = T.pairs_from_trc([walk], [walk], h, m, marker_names=A.UPPER_RESPONSES)
    cfg = T.TrainConfig(num_layers=1, hidden=16, window=4, batch_size=2, epochs=1, steps_per_epoch=1)

    def train_on(n):
        sub = T.pairs_from_arrays([pairs.keypoints_world_m[0][: n + 40]], [pairs.markers_world_m[0][: n + 40]],
                                  h, m, pairs.marker_names)
        T.train(sub, A.UPPER_FEATURES, cfg, progress=False)

    train_on(LENGTHS[0])
    over_lengths("train (validation of 20 % of a trial)", lambda n: train_on(n))
    has_rate = "rate_hz" in inspect.signature(A.augment_sequence).parameters
    print(f"{'function':<40} {'lengths':>7} {'compiles':>8}")
    for r in rows:
        print(f"{r['function']:<40} {r['lengths']:>7} {r['compiles']:>8}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    prev = json.loads(out.read_text()) if out.is_file() else {}
    prev[args.label or ("after" if has_rate else "before")] = {
        "rows": rows, "lengths": LENGTHS, "machine": machine_info("counts, not timings"),
    }
    out.write_text(json.dumps(prev, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
