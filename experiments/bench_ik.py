"""Benchmark: humar-jax IK vs OpenSim 4.6 InverseKinematics on the same marker file, in one run.

    python experiments/bench_ik.py [--trc ../shared/data/opencap_walk/walk.trc]
        [--osim ../shared/data/opencap_walk/LaiArnoldModified2017_poly_withArms_weldHand_scaled.osim]
        [--height 1.86 --mass 83] [--repeats 5] [--out results/bench_ik.json]

OpenSim side: the scaled LaiArnold model OpenCap fitted, OpenCap's marker weights
(:data:`humar_jax.ik.solve.OPENCAP_MARKER_WEIGHTS`), accuracy 1e-5, constraints enforced (OpenCap's
``Setup_IK.xml``), timed two ways: (a) ``InverseKinematicsTool.run()`` on a setup XML written
into a temp dir (whole tool: file I/O included), (b) the bare ``InverseKinematicsSolver.track``
loop (per-frame solve only, the fair per-frame number). Marker RMS per frame from the solver.

Ours: the same TRC, a model from height and mass (or ``--static A:B``), the same weights, the
jitted ``solve_sequence`` (compile excluded, ``block_until_ready``), one stream; then
``solve_streams`` batched over S streams for throughput.

Speed against OpenSim is reported as a **ratio timed in the same run, interleaved**: frame by
frame, OpenSim's ``track`` and our warm-started ``solve_frame`` are called in alternation on the same
markers (each carrying its own state), so that load changes hit both alike; the load average is
recorded before and after. Accuracy is given for each calibration: the default (height and mass,
segments rescaled to the trial), ``--static auto`` (which picks its calibration window on the very
trial it is scored on, so it flatters itself) and fixed windows.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from humar_jax.paths import shared_data_dir

REPO = Path(__file__).resolve().parents[1]
DATA = shared_data_dir() / "opencap_walk"


def machine() -> dict:
    from _bench import machine_info  # experiments/_bench.py (this folder is on sys.path)

    return machine_info("medians of repeats; peer comparison interleaved frame by frame")


def interleaved_vs_opensim(model_path: Path, trc_path: Path, height_m: float, mass_kg: float, rounds: int) -> dict:
    """OpenSim ``track`` and our ``solve_frame_jit`` alternated frame by frame (default calibration)."""
    import jax.numpy as jnp

    from _bench import load_info, ratio_of_medians, time_interleaved
    from humar_jax.body.osim import opensim_ik_solver
    from humar_jax.body.scaling import rescale_to_trial
    from humar_jax.ik import solve as ik
    from humar_jax.ik.run import build_model, map_markers
    from humar_jax.io.trc import read_trc_world

    omodel, state, solver, times = opensim_ik_solver(model_path, trc_path, ik.OPENCAP_MARKER_WEIGHTS)  # keep the model alive
    state.setTime(times[0])
    solver.assemble(state)

    trc, p, _ = read_trc_world(trc_path)
    model = build_model(p, trc.names, height_m, mass_kg, None)
    model, _ = rescale_to_trial(model, p, trc.names)
    targets, _ = map_markers(p, trc.names)
    frames = [jnp.asarray(t, jnp.float32) for t in targets]
    w = jnp.asarray(ik.opencap_marker_weights())
    cfg = ik.default_config()
    carry = {"x": ik.initial_pose_jit(model, frames[0], w, cfg).x}
    n = len(times)

    def opensim_frame(i):
        state.setTime(times[i % n])
        solver.track(state)

    def ours_frame(i):
        carry["x"] = ik.solve_frame_jit(model, frames[i % n], w, carry["x"], cfg).x
        return carry["x"]

    before = load_info()
    t = time_interleaved({"opensim_track": opensim_frame, "ours_solve_frame": ours_frame}, rounds)
    after = load_info()
    return {"calibration": "default: height and mass, segments rescaled to the trial", "rounds": rounds,
            "opensim_ms_median": 1e3 * float(np.median(t["opensim_track"])),
            "ours_ms_median": 1e3 * float(np.median(t["ours_solve_frame"])),
            "speedup_opensim_over_ours": ratio_of_medians(t, "opensim_track", "ours_solve_frame"),
            "load_before": before, "load_after": after}


def _setup_xml(model_path: Path, trc_path: Path, out_mot: Path, weights: dict[str, float],
               t0: float, t1: float) -> str:
    tasks = "\n".join(
        f'<IKMarkerTask name="{n}"><apply>true</apply><weight>{w:g}</weight></IKMarkerTask>'
        for n, w in weights.items()
    )
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<InverseKinematicsTool name="bench">
<results_directory>{out_mot.parent}</results_directory>
<model_file>{model_path}</model_file>
<constraint_weight>Inf</constraint_weight>
<accuracy>1e-05</accuracy>
<IKTaskSet><objects>
{tasks}
</objects><groups /></IKTaskSet>
<marker_file>{trc_path}</marker_file>
<coordinate_file>Unassigned</coordinate_file>
<time_range>{t0:.6f} {t1:.6f}</time_range>
<report_errors>true</report_errors>
<output_motion_file>{out_mot}</output_motion_file>
<report_marker_locations>false</report_marker_locations>
</InverseKinematicsTool>
</OpenSimDocument>
"""


def opensim_tool(model_path: Path, trc_path: Path, weights: dict[str, float], t0: float,
                 t1: float, workdir: Path) -> tuple[float, Path]:
    """Run the InverseKinematicsTool from a setup XML in ``workdir``; returns (seconds, .mot)."""
    import opensim as osim

    out_mot = workdir / "opensim_ik.mot"
    setup = workdir / "setup_ik.xml"
    setup.write_text(_setup_xml(model_path, trc_path, out_mot, weights, t0, t1))
    tool = osim.InverseKinematicsTool(str(setup))
    start = time.perf_counter()
    tool.run()
    return time.perf_counter() - start, out_mot


def opensim_solver(model_path: Path, trc_path: Path, weights: dict[str, float]) -> dict:
    """Bare ``InverseKinematicsSolver``: per-frame ``track`` seconds and marker RMS (m)."""
    import opensim as osim

    from humar_jax.body.osim import opensim_ik_solver

    omodel, state, solver, times = opensim_ik_solver(model_path, trc_path, weights)  # keep the model alive: the solver points into it
    state.setTime(times[0])
    solver.assemble(state)
    per_frame_s, rms_m = [], []
    for t in times:
        state.setTime(t)
        start = time.perf_counter()
        solver.track(state)
        per_frame_s.append(time.perf_counter() - start)
        n = solver.getNumMarkersInUse()
        sq = osim.SimTKArrayDouble()
        solver.computeCurrentSquaredMarkerErrors(sq)
        rms_m.append(float(np.sqrt(np.mean([sq.getElt(i) for i in range(n)]))))
    return {"per_frame_s": per_frame_s, "rms_m": rms_m, "n_markers": int(solver.getNumMarkersInUse())}


# ----------------------------------------------------------------------------- ours


def _median_time(fn, repeats: int) -> tuple[float, float]:
    ts = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - start)
    return statistics.median(ts), min(ts)


def ours_on_trc(trc_path: Path, height_m: float, mass_kg: float, static, repeats: int) -> dict:
    """Our IK on the whole TRC: one jitted scan over all frames (compile excluded)."""
    import jax
    import jax.numpy as jnp

    from humar_jax.ik import solve as ik
    from humar_jax.io.trc import read_trc_world
    from humar_jax.ik.run import build_model, map_markers

    trc, p, _ = read_trc_world(trc_path)
    label = None
    if static == "auto":
        from humar_jax.ik.run import auto_calibrate

        start = time.perf_counter()
        model, label = auto_calibrate(p, trc.names, trc.time_s, height_m, mass_kg)
        auto_s = time.perf_counter() - start
        static = None
    else:
        model = build_model(p, trc.names, height_m, mass_kg, static)
    from humar_jax.body.scaling import rescale_to_trial

    model, _ = rescale_to_trial(model, p, trc.names)  # as `humar ik` does by default
    targets, _ = map_markers(p, trc.names)
    tgt = jnp.asarray(targets, jnp.float32)
    w = jnp.asarray(ik.opencap_marker_weights())
    cfg = ik.default_config()
    x0 = ik.initial_pose_jit(model, tgt[0], w, cfg).x
    res = ik.solve_sequence_jit(model, tgt, w, x0, cfg)  # compile
    jax.block_until_ready(res)
    med, best = _median_time(lambda: jax.block_until_ready(ik.solve_sequence_jit(model, tgt, w, x0, cfg)), repeats)
    n = tgt.shape[0]

    # the live-loop pattern: one jitted call per frame from Python (dispatch overhead included)
    x = x0
    jax.block_until_ready(ik.solve_frame_jit(model, tgt[0], w, x, cfg))
    per_call = []
    frames = [tgt[i] for i in range(n)]
    for _ in range(max(1, repeats // 2)):
        x = x0
        start = time.perf_counter()
        for f in frames:
            x = ik.solve_frame_jit(model, f, w, x, cfg).x
        jax.block_until_ready(x)
        per_call.append((time.perf_counter() - start) / n)
    rms = np.asarray(res.residual_rms_m)
    return {
        "frames": int(n),
        "calibration": (f"--static auto ({label}; picked on the scored trial)" if label else
                        f"static frames {static[0]}:{static[1]}" if static else f"height {height_m} m, mass {mass_kg} kg")
        + ", segments rescaled to the trial",
        "auto_calibration_s": auto_s if label else None,
        "ms_per_frame_scan": 1e3 * med / n,
        "ms_per_frame_scan_min": 1e3 * best / n,
        "ms_per_frame_python_loop": 1e3 * statistics.median(per_call),
        "marker_rms_mm_median": float(np.nanmedian(rms) * 1e3),
        "marker_rms_mm_mean": float(np.nanmean(rms) * 1e3),
        "converged_fraction": float(np.mean(np.asarray(res.converged))),
        "iterations_per_frame": cfg.iterations,
    }


def batched_throughput(streams_list, n_frames: int, repeats: int) -> list[dict]:
    """``solve_streams`` over S independent streams (the walk's first frames, replicated)."""
    import jax
    import jax.numpy as jnp

    from humar_jax.ik import solve as ik
    from humar_jax.io.trc import read_trc_world
    from humar_jax.ik.run import map_markers
    from humar_jax.body.model import default_model

    trc, p, _ = read_trc_world(DATA / "walk.trc")
    targets, _ = map_markers(p, trc.names)
    model = default_model(1.86, 83.0)
    w = jnp.asarray(ik.opencap_marker_weights())
    cfg = ik.default_config()
    x0 = ik.initial_pose_jit(model, jnp.asarray(targets[0], jnp.float32), w, cfg).x
    out = []
    for s in streams_list:
        rng = np.random.default_rng(s)
        tgt = np.stack([targets[:n_frames] + rng.normal(0, 0.002, (n_frames,) + targets.shape[1:]) for _ in range(s)])
        tgt = jnp.asarray(tgt, jnp.float32)
        xs = jnp.broadcast_to(x0, (s, x0.shape[0]))
        jax.block_until_ready(ik.solve_streams_jit(model, tgt, w, xs, cfg))
        med, best = _median_time(lambda: jax.block_until_ready(ik.solve_streams_jit(model, tgt, w, xs, cfg)), repeats)
        out.append({"streams": s, "frames_per_stream": n_frames,
                    "frames_per_s": s * n_frames / med,
                    "ms_per_frame_per_stream": 1e3 * med / (s * n_frames),
                    "ms_per_step_all_streams": 1e3 * med / n_frames})
    return out


def round_trip(noise_mm_list, seeds, n_frames: int) -> list[dict]:
    """Random smooth motions within the limits -> FK markers (+ isotropic noise, given as 3D RMS)
    -> IK (initial_pose on frame 0, then warm-started): joint-angle RMSE vs the truth."""
    import jax.numpy as jnp

    sys.path.insert(0, str(REPO / "tests"))
    from test_ik import angle_rmse_deg, fk_markers, smooth_motion  # the test suite's generator

    from humar_jax.ik import solve as ik
    from humar_jax.body.model import default_model

    model = default_model(1.72, 70.0)
    w = jnp.asarray(ik.opencap_marker_weights())
    cfg = ik.default_config()
    out = []
    for gimbal in (False, True):
        for noise in noise_mm_list:
            rmses, lower, upper, rms = [], [], [], []
            for seed in seeds:
                x = smooth_motion(model, n_frames, seed, avoid_gimbal=not gimbal)
                m = np.asarray(fk_markers(model, jnp.asarray(x, jnp.float32)))
                m = m + np.random.default_rng(100 + seed).normal(0, noise * 1e-3 / np.sqrt(3), m.shape)
                tgt = jnp.asarray(m, jnp.float32)
                x0 = ik.initial_pose_jit(model, tgt[0], w, cfg).x
                res = ik.solve_sequence_jit(model, tgt, w, x0, cfg)
                est = np.asarray(res.x)
                rmses.append(angle_rmse_deg(est, x))
                d = np.degrees(est[:, 6:] - x[:, 6:])
                lower.append(float(np.sqrt(np.mean(d[:, [0, 1] + list(range(7, 12)) + list(range(17, 22))] ** 2))))
                upper.append(float(np.sqrt(np.mean(d[:, list(range(2, 7)) + list(range(12, 17))] ** 2))))
                rms.append(float(np.nanmedian(np.asarray(res.residual_rms_m)) * 1e3))
            out.append({"noise_mm_3d_rms": noise, "shoulder_gimbal_lock_included": gimbal,
                        "joint_rmse_deg_median": statistics.median(rmses),
                        "joint_rmse_deg_max": max(rmses),
                        "trunk_legs_rmse_deg_median": statistics.median(lower),
                        "arms_rmse_deg_median": statistics.median(upper),
                        "marker_rms_mm_median": statistics.median(rms),
                        "sequences": len(seeds), "frames_each": n_frames})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trc", default=str(DATA / "walk.trc"))
    ap.add_argument("--osim", default=str(DATA / "LaiArnoldModified2017_poly_withArms_weldHand_scaled.osim"))
    ap.add_argument("--height", type=float, default=1.86)
    ap.add_argument("--mass", type=float, default=83.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--windows", default="0:10,50:60,100:110,150:160,200:210",
                    help="walking-trial windows to calibrate on in addition to height/mass scaling")
    ap.add_argument("--skip-opensim", action="store_true")
    ap.add_argument("--out", default=str(REPO / "results" / "bench_ik.json"))
    args = ap.parse_args(argv)

    from humar_jax.ik import solve as ik

    trc = Path(args.trc)
    result = {"machine": machine(), "trc": str(trc), "opensim_model": args.osim,
              "marker_weights": "OpenCap Setup_IK.xml (humar_jax.ik.solve.OPENCAP_MARKER_WEIGHTS)"}
    if not args.skip_opensim:
        import opensim as osim

        osim.Logger.removeFileSink()  # OpenSim would write opensim.log where it loads the model (the shared data)
        osim.Logger.setLevelString("warn")
        runs = [opensim_solver(Path(args.osim), trc, ik.OPENCAP_MARKER_WEIGHTS) for _ in range(max(1, args.repeats // 2))]
        per_frame = [statistics.median(r["per_frame_s"]) for r in runs]
        tool_s = []
        with tempfile.TemporaryDirectory() as tmp:
            n_frames = len(runs[0]["rms_m"])
            for _ in range(max(1, args.repeats // 2)):
                s, _ = opensim_tool(Path(args.osim), trc, ik.OPENCAP_MARKER_WEIGHTS, 0.0, 1e6, Path(tmp))
                tool_s.append(s)
        rms = np.asarray(runs[0]["rms_m"])
        result["opensim"] = {
            "version": osim.__version__, "accuracy": 1e-5, "constraint_weight": "Inf",
            "frames": n_frames,
            "ms_per_frame_solver_track": 1e3 * statistics.median(per_frame),
            "ms_per_frame_tool_run": 1e3 * statistics.median(tool_s) / n_frames,
            "marker_rms_mm_median": float(np.median(rms) * 1e3),
            "marker_rms_mm_mean": float(np.mean(rms) * 1e3),
        }
    ours = [ours_on_trc(trc, args.height, args.mass, None, args.repeats),
            ours_on_trc(trc, args.height, args.mass, "auto", args.repeats)]
    for wdw in filter(None, args.windows.split(",")):
        a, b = (int(v) for v in wdw.split(":"))
        ours.append(ours_on_trc(trc, args.height, args.mass, (a, b), args.repeats))
    result["ours"] = ours
    if not args.skip_opensim:
        result["interleaved"] = interleaved_vs_opensim(Path(args.osim), trc, args.height, args.mass,
                                                       rounds=max(200, 3 * result["opensim"]["frames"]))
    result["batched"] = batched_throughput([1, 8, 32, 128], 64, args.repeats)
    result["round_trip"] = round_trip([0, 5, 10, 20], seeds=list(range(8)), n_frames=64)

    print(f"\nmachine: {result['machine']['cpu']}, {result['machine']['cores']} cores (shared); medians of {args.repeats}")
    if "opensim" in result:
        o = result["opensim"]
        print(f"OpenSim {o['version']} IK: {o['ms_per_frame_solver_track']:.2f} ms/frame (solver.track), "
              f"{o['ms_per_frame_tool_run']:.2f} ms/frame (tool.run incl. I/O); marker RMS median {o['marker_rms_mm_median']:.1f} mm")
    if "interleaved" in result:
        iv = result["interleaved"]
        sp = iv["speedup_opensim_over_ours"]
        print(f"interleaved, frame by frame ({iv['rounds']} rounds, load {iv['load_before']['loadavg_1m']:.2f} -> "
              f"{iv['load_after']['loadavg_1m']:.2f}): OpenSim track {iv['opensim_ms_median']:.2f} ms, ours "
              f"solve_frame {iv['ours_ms_median']:.3f} ms: OpenSim/ours = {sp['ratio']:.1f}x "
              f"(per-frame p10-p90 {sp['per_round_p10']:.1f}-{sp['per_round_p90']:.1f}x)")
    print(f"{'ours (accuracy; the first row is the default `humar ik`)':62s} {'ms/frame scan':>14s} {'py loop':>8s} {'RMS med':>8s}")
    for r in ours:
        print(f"{r['calibration']:62s} {r['ms_per_frame_scan']:14.3f} {r['ms_per_frame_python_loop']:8.3f} "
              f"{r['marker_rms_mm_median']:8.1f}")
    print("batched (vmap over streams):")
    for b in result["batched"]:
        print(f"  S={b['streams']:4d}: {b['frames_per_s']:9.0f} frames/s, {b['ms_per_frame_per_stream']:.4f} ms/frame/stream")
    print("round trip (joint RMSE deg, median over sequences):")
    for r in result["round_trip"]:
        print(f"  noise {r['noise_mm_3d_rms']:4.0f} mm, gimbal {'in ' if r['shoulder_gimbal_lock_included'] else 'out'}: "
              f"all {r['joint_rmse_deg_median']:.3f} (max {r['joint_rmse_deg_max']:.3f}), trunk+legs "
              f"{r['trunk_legs_rmse_deg_median']:.3f}, arms {r['arms_rmse_deg_median']:.3f}; marker RMS {r['marker_rms_mm_median']:.1f} mm")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
