"""``humar ik``: marker TRC (OpenCap ``_study`` names) -> joint angles as an OpenSim ``.mot``."""

from __future__ import annotations

import argparse
import sys

#: Most LM iterations per frame ``--iterations`` accepts.
MAX_ITERATIONS = 200


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trc", required=True, help="marker TRC with OpenCap-named markers (e.g. *_LSTM.trc)")
    parser.add_argument("--out", required=True, help="output joint angles (.mot, degrees)")
    parser.add_argument("--osim-out", default=None, metavar="MODEL.osim",
                        help="also write the subject-scaled OpenSim model the angles were fitted with "
                             "(same coordinates and markers), so OpenSim plays the .mot on it")
    parser.add_argument("--static", default=None, metavar="A:B",
                        help="frame range (0-based, stop exclusive) of a standing pose to calibrate the "
                             "subject on, or 'auto' (no static pose: try 8 windows of the trial and keep "
                             "the model with the lowest marker RMS); default: scale the model from "
                             "--height/--mass")
    parser.add_argument("--static-trc", default=None, metavar="STATIC.trc",
                        help="calibrate on this separate static trial (all frames, or --static A:B of it)")
    parser.add_argument("--height", type=float, default=1.72, help="subject height in metres (default 1.72)")
    parser.add_argument("--mass", type=float, default=70.0, help="subject mass in kg (default 70)")
    parser.add_argument("--up", choices=("y", "z"), default=None,
                        help="the TRC's up axis (default: detected from the marker names)")
    parser.add_argument("--iterations", type=int, default=None,
                        help="LM iterations per frame (default 8)")
    parser.add_argument("--keypoint-weight", type=float, default=None,
                        help="also fit Halpe26 keypoints found in the TRC with this weight (default 0: off)")
    parser.add_argument("--no-rescale", action="store_true",
                        help="keep the calibrated segment lengths (default: scale each segment to the "
                             "trial's median marker distances, humar_jax.body.scaling)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    import numpy as np

    from humar_jax.ik import solve as ik
    from humar_jax.io.mot import write_mot
    from humar_jax.io.trc import read_trc_world
    from humar_jax.errors import ConfigError
    from pathlib import Path

    from humar_jax.safe_io import check_outputs, staged
    from humar_jax.validate import check_count, check_range, check_subject
    from humar_jax.ik.run import auto_calibrate, build_model, run_ik
    from humar_jax.validate import parse_frame_range

    check_subject(args.height, args.mass)  # before any reading: a unit slip fails fast
    check_outputs({"--trc": args.trc, "--static-trc": args.static_trc}, {"--out": args.out, "--osim-out": args.osim_out})
    config = ik.default_config()
    if args.iterations is not None:
        iterations = check_count("--iterations", args.iterations, 1, MAX_ITERATIONS,
                                 "LM converges in about 8; more only costs time")
        config = dataclasses.replace(config, iterations=iterations)
    if args.keypoint_weight is not None:
        weight = check_range("--keypoint-weight", args.keypoint_weight, 0.0, 1e3, "a weight relative to the markers' 1")
        config = dataclasses.replace(config, keypoint_weight=weight)
    trc, p_world, up = read_trc_world(args.trc, up=args.up, verify_up=True)
    model, static = None, None
    if args.static_trc and args.static == "auto":
        raise ConfigError("--static auto calibrates on the trial itself; it cannot be combined with --static-trc")
    if args.static_trc:
        st, p_static, _ = read_trc_world(args.static_trc, up=args.up, verify_up=True)
        window = parse_frame_range(args.static, st.num_frames) if args.static else (0, st.num_frames)
        model = build_model(p_static, st.names, args.height, args.mass, window)
        how = f"calibrated on {args.static_trc} frames {window[0]}:{window[1]}"
    elif args.static == "auto":
        model, label = auto_calibrate(p_world, trc.names, trc.time_s, args.height, args.mass, config=config,
                                      rescale=not args.no_rescale)
        how = f"auto-calibrated ({label} gave the lowest marker RMS)"
    elif args.static:
        static = parse_frame_range(args.static, trc.num_frames)
        how = f"calibrated on frames {args.static}"
    else:
        how = f"scaled to {args.height} m, {args.mass} kg"
    result = run_ik(p_world, trc.names, trc.time_s, height_m=args.height, mass_kg=args.mass,
                    static=static, config=config, model=model, progress=not args.quiet,
                    rescale=not args.no_rescale)
    with staged(args.out, args.osim_out) as (mot_tmp, osim_tmp):  # both files or neither
        if args.osim_out:
            from humar_jax.body.osim import write_osim

            write_osim(osim_tmp, result.model, name=Path(args.osim_out).stem)
        write_mot(mot_tmp, result.time_s, result.root, result.q_rad, model_file=args.osim_out)
    rms_mm = result.residual_rms_m * 1e3
    ok = np.isfinite(rms_mm)
    print(f"{args.trc}: {trc.num_frames} frames, {len(result.markers_used)} markers, {up.upper()}-up; model {how}")
    if ok.any():
        print(f"marker RMS [mm]: median {np.median(rms_mm[ok]):.1f}, mean {np.mean(rms_mm[ok]):.1f}, "
              f"95th pct {np.percentile(rms_mm[ok], 95):.1f}, max {np.max(rms_mm[ok]):.1f}; "
              f"converged {int(result.converged.sum())}/{trc.num_frames} frames")
    if result.scale_factors:
        from humar_jax.body.scaling import PLAUSIBLE_FACTOR

        lo, hi = PLAUSIBLE_FACTOR
        changed = [f"{k} x{v:.2f}" + ("" if lo < v < hi else " (implausible: not applied)")
                   for k, v in result.scale_factors.items() if abs(v - 1.0) > 0.02]
        print("segments rescaled to the trial: " + (", ".join(changed) if changed else "none (already within 2 %)"))
    print(f"wrote {args.out}" + (f" and {args.osim_out}" if args.osim_out else ""), file=sys.stdout)
    return 0
