"""Benchmark the LSTM marker augmenter on this CPU: JAX streaming step vs onnxruntime windows.

Measures (medians over repeated calls, after warm-up):

* JAX streaming ``step`` per frame: single stream, 64 and 4096 streams (batched), both the public
  NumPy-facing ``step`` (with its input checks) and the bare jitted kernel;
* JAX 30-frame window (OpenCap's real-time mode: a fresh run over the last 30 frames per frame);
* onnxruntime on the real ONNX models (lower + upper, as Pose2Sim runs them) at T=1 and T=30;
* ours vs onnxruntime as ratios timed in the same run, interleaved call by call (load recorded):
  our streaming step against onnxruntime at T=1 (the same work per frame) and at T=30 (OpenCap's
  real-time window, what a live OpenCap-style loop runs per frame);
* how much the 30-frame window's markers differ from streaming on real data (mm).

Usage: ``python experiments/bench_augmenter.py [--reps N]``; writes ``results/bench_augmenter.json``.
Needs the weights (``humar augmenter install``) and ``../shared/data`` for the real-data numbers.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from _bench import load_info, machine_info, ratio_of_medians, time_call, time_interleaved
from humar_jax.augmenter import net as A
from humar_jax.augmenter.stream import _sequence_jit, _step_jit, raw_features
from humar_jax.augmenter.weights import default_weights_dir, onnx_path
from humar_jax.io.trc import read_trc_world
from humar_jax.paths import shared_data_dir

DEMO = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc"
WALK = "opencap_walk/walk.trc"


def _median_s(fn, reps: int) -> float:
    """Median wall time of ``fn`` in seconds (:func:`_bench.time_call`; the minimum is kept in ``_LAST_MIN``)."""
    global _LAST_MIN
    times = time_call(fn, min_repeats=reps, min_seconds=0.5, max_repeats=max(reps, 2000))
    _LAST_MIN = min(times)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=300)
    ap.add_argument("--out", default="results/bench_augmenter.json")
    args = ap.parse_args()
    aug = A.load_augmenter()
    trc, p, _ = read_trc_world(shared_data_dir() / DEMO)
    kp = A.halpe26_from_named(trc.names, p, aug.parts).astype(np.float32)
    h, m = 1.72, 70.0
    rows = []

    # --- JAX streaming step -------------------------------------------------------------------
    for batch in (1, 64, 4096):
        shape = () if batch == 1 else (batch,)
        frame = np.broadcast_to(kp[50], (*shape, 26, 3)).copy()
        frame_j = jnp.asarray(frame)
        state = A.init_state(aug, shape)
        reps = args.reps if batch < 4096 else max(20, args.reps // 10)

        def public(state=state, frame=frame):
            s, mk = A.step(aug, state, frame, h, m)
            mk.block_until_ready()

        def kernel(state=state, frame_j=frame_j):
            s, mk, _ = _step_jit(aug, state, frame_j, h, m)
            mk.block_until_ready()

        for api, fn in (("step (public)", public), ("jitted kernel", kernel)):
            t = _median_s(fn, reps)
            rows.append({"impl": "jax streaming", "api": api, "streams": batch, "frames_per_call": 1,
                         "ms_per_call": t * 1e3, "ms_per_call_min": _LAST_MIN * 1e3, "ms_per_frame_per_stream": t * 1e3 / batch})

    # --- JAX 30-frame window (one window = one output frame) -----------------------------------
    win = jnp.asarray(kp[21:51])

    def jax_window():
        _, mk, _ = _sequence_jit(aug, win, h, m)
        mk.block_until_ready()

    t = _median_s(jax_window, args.reps)
    rows.append({"impl": "jax 30-frame window", "api": "jitted kernel", "streams": 1, "frames_per_call": 30,
                 "ms_per_call": t * 1e3, "ms_per_call_min": _LAST_MIN * 1e3, "ms_per_frame_per_stream": t * 1e3})

    # --- onnxruntime (Pose2Sim's runtime), lower + upper per call ------------------------------
    import onnxruntime as ort

    root = default_weights_dir()
    stats = []
    for part, feats in (("lower", A.LOWER_FEATURES), ("upper", A.UPPER_FEATURES)):
        stats.append((feats, np.load(root / f"v0.3_{part}/mean.npy"), np.load(root / f"v0.3_{part}/std.npy")))
    inputs = []
    for feats, mean, std in stats:
        x, _ = raw_features(kp.astype(float), h, m, feats)
        inputs.append(((x - mean) / std).astype(np.float32))
    for threads in (0, 1):  # 0 = onnxruntime's default (as Pose2Sim runs it), 1 = one thread
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        sessions = [ort.InferenceSession(str(onnx_path(part)), opts, providers=["CPUExecutionProvider"]) for part in ("lower", "upper")]
        for t_len in (1, 30):

            def ort_call(t_len=t_len, sessions=sessions):
                for sess, x in zip(sessions, inputs):
                    sess.run(["output_0"], {"inputs": x[None, 51 - t_len : 51]})

            t = _median_s(ort_call, max(30, args.reps // 3))
            rows.append({"impl": f"onnxruntime T={t_len}", "api": f"run x2, {'default' if threads == 0 else '1'} thread(s)",
                         "streams": 1, "frames_per_call": t_len, "ms_per_call": t * 1e3, "ms_per_call_min": _LAST_MIN * 1e3,
                         "ms_per_frame_per_stream": t * 1e3})

    # --- interleaved: ours vs onnxruntime (default threads), call by call ------------------------
    opts = ort.SessionOptions()
    sessions = [ort.InferenceSession(str(onnx_path(part)), opts, providers=["CPUExecutionProvider"]) for part in ("lower", "upper")]
    state1 = A.init_state(aug)
    frames_j = [jnp.asarray(kp[i]) for i in range(len(kp))]

    def ours(i):
        return _step_jit(aug, state1, frames_j[30 + i % 60], h, m)[1]

    def ort_window(t_len):
        def call(i):
            end = 31 + i % 60
            for sess, x in zip(sessions, inputs):
                sess.run(["output_0"], {"inputs": x[None, end - t_len : end]})
        return call

    load_before = load_info()
    t = time_interleaved({"ours_step": ours, "ort_T1": ort_window(1), "ort_T30": ort_window(30)}, max(200, args.reps))
    interleaved = {"load_before": load_before, "load_after": load_info(),
                   "ms_median": {k: 1e3 * float(np.median(v)) for k, v in t.items()},
                   "ort_T1_over_ours": ratio_of_medians(t, "ort_T1", "ours_step"),
                   "ort_T30_over_ours": ratio_of_medians(t, "ort_T30", "ours_step")}

    # --- window vs streaming on real data ------------------------------------------------------
    diffs = {}
    for name, rel, hh, mm in (("pose2sim_demo", DEMO, 1.72, 70.0), ("opencap_walk", WALK, 1.86, 83.0)):
        t_, p_, _ = read_trc_world(shared_data_dir() / rel)
        k = A.halpe26_from_named(t_.names, p_, aug.parts)
        s = np.asarray(A.augment_sequence(aug, k, hh, mm))
        w = np.asarray(A.augment_windowed(aug, k, hh, mm, window=30))
        d = np.linalg.norm(w - s, axis=-1)[30:] * 1e3  # frames whose window is full
        diffs[name] = {"frames": int(len(k)), "median_mm": float(np.median(d)), "p95_mm": float(np.percentile(d, 95)),
                       "max_mm": float(d.max()), "lower_median_mm": float(np.median(d[:, :35])),
                       "upper_median_mm": float(np.median(d[:, 35:]))}

    machine = {**machine_info("medians; the onnxruntime comparison interleaved"), "onnxruntime": ort.__version__}
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, jax {machine['jax']}, onnxruntime {machine['onnxruntime']}")
    print(f"{'implementation':24s} {'api':24s} {'streams':>7s} {'T':>3s} {'ms/call':>9s} {'(min)':>9s} {'ms/frame/stream':>16s}")
    for r in rows:
        print(f"{r['impl']:24s} {r['api']:24s} {r['streams']:7d} {r['frames_per_call']:3d} {r['ms_per_call']:9.3f} "
              f"{r['ms_per_call_min']:9.3f} {r['ms_per_frame_per_stream']:16.5f}")
    iv = interleaved
    print(f"interleaved (load {iv['load_before']['loadavg_1m']:.2f} -> {iv['load_after']['loadavg_1m']:.2f}): ours step "
          f"{iv['ms_median']['ours_step']:.3f} ms, onnxruntime T=1 {iv['ms_median']['ort_T1']:.3f} ms "
          f"({iv['ort_T1_over_ours']['ratio']:.1f}x ours), T=30 {iv['ms_median']['ort_T30']:.3f} ms "
          f"({iv['ort_T30_over_ours']['ratio']:.1f}x ours)")
    print("30-frame window vs streaming (frames >= 30):")
    for k_, v in diffs.items():
        print(f"  {k_:14s} median {v['median_mm']:.2f} mm, p95 {v['p95_mm']:.2f} mm, max {v['max_mm']:.2f} mm "
              f"(lower {v['lower_median_mm']:.2f}, upper {v['upper_median_mm']:.2f})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": machine, "latency": rows, "interleaved_vs_onnxruntime": interleaved,
                               "window_vs_streaming": diffs}, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
