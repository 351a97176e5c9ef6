"""``humar augment``: keypoint TRC -> TRC of the keypoints plus the 43 augmented ``_study`` markers."""

from __future__ import annotations

import argparse
import warnings

#: Longest ``--window`` (frames): each frame re-runs the network over the window.
MAX_WINDOW = 600
#: Most ``window x frames`` steps of the windowed mode (its windows are built in memory at once).
MAX_WINDOW_STEPS = 5_000_000


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trc", required=True, help="input TRC of named keypoints (Pose2Sim / OpenCap names)")
    parser.add_argument("--height", type=float, required=True, help="subject height in metres (e.g. 1.72)")
    parser.add_argument("--mass", type=float, required=True, help="subject mass in kg (e.g. 70)")
    parser.add_argument("--out", required=True, help="output TRC: the input keypoints followed by the markers")
    parser.add_argument("--up", choices=("y", "z"), default=None,
                        help="input up axis: y (OpenSim, Pose2Sim, OpenCap) or z; detected from the head and "
                        "feet keypoints when omitted. The output keeps the input's axes and units")
    parser.add_argument(
        "--feet-on-floor",
        action="store_true",
        help="Pose2Sim's visual offset: shift every point vertically so that the lowest augmented "
        "marker over the trial sits at 10 mm (non-causal; off by default)",
    )
    parser.add_argument("--window", type=int, default=0, metavar="N",
                        help="re-run a fresh network over the last N frames at each frame (OpenCap's "
                        "real-time mode, N = 30) instead of streaming; 0 = streaming (default)")
    parser.add_argument("--substeps", type=int, default=0, metavar="K",
                        help="LSTM steps per input frame; 0 (default) = automatic from the TRC's DataRate so that "
                        "the network runs near the rate it was trained at (60 Hz for the installed model: 6 at "
                        "10 Hz, 2 at 30 Hz, 1 at 60 Hz; a --model checkpoint's own rate); 1 = no rate adaptation "
                        "(one step per frame, the plain behaviour)")
    parser.add_argument("--allow-rate-mismatch", action="store_true",
                        help="run even where --substeps leaves the network far from its training rate (a warning "
                        "instead of an error)")
    parser.add_argument("--model", default=None, help="a checkpoint from `humar augmenter train` instead of the installed model")
    parser.add_argument("--weights", default=None, help="folder of installed weights (default: the user cache)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from humar_jax.augmenter import net as A
    from humar_jax.errors import ConfigError
    from humar_jax.io.trc import read_trc_world, write_trc
    from humar_jax.safe_io import check_outputs
    from humar_jax.validate import check_count, check_subject

    check_subject(args.height, args.mass)  # before any loading: a unit slip fails fast
    check_count("--window", args.window, 0, MAX_WINDOW, "0 streams; OpenCap's real-time mode uses 30")
    check_count("--substeps", args.substeps, 0, 60, "0 picks it from the rate")
    check_outputs({"--trc": args.trc, "--model": args.model}, {"--out": args.out})
    if args.model:
        from humar_jax.augmenter.train import load_trained

        aug = load_trained(args.model)
    else:
        aug = A.load_augmenter(args.weights)
    trc, p_world, up = read_trc_world(args.trc, args.up, verify_up=True)
    kp = A.halpe26_from_named(trc.names, p_world, aug.parts)
    A.check_keypoint_scale(kp, args.height, source=str(args.trc))
    if args.window * trc.num_frames > MAX_WINDOW_STEPS:  # (T, N) windows are held in memory at once
        raise ConfigError(f"--window {args.window} over {trc.num_frames} frames is {args.window * trc.num_frames:.3g} "
                          f"network steps, more than the {MAX_WINDOW_STEPS:.0e} allowed; use a smaller --window "
                          "or split the trial")
    rate = dict(rate_hz=trc.rate_hz, substeps=args.substeps or None, allow_rate_mismatch=args.allow_rate_mismatch)
    substeps, stride = A.plan_rate(**rate, training_rate_hz=aug.training_rate_hz)  # refuses (or warns, once) before any work where the rate is far off
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", A.AugmenterRateWarning)
        if args.window > 0:
            markers = A.augment_windowed(aug, kp, args.height, args.mass, window=args.window, **rate)
        else:
            markers = A.augment_sequence(aug, kp, args.height, args.mass, **rate)
    markers = np.asarray(markers, dtype=float)
    # An input that already holds augmented markers (e.g. OpenCap's PostAugmentation TRC): replace them.
    marker_names = set(aug.marker_names)
    keep = [i for i, n in enumerate(trc.names) if n not in marker_names]
    replaced = len(trc.names) - len(keep)
    out = np.concatenate([p_world[:, keep], markers], axis=1)
    shift = 0.0
    if args.feet_on_floor:
        shift = float(np.nanmin(markers[..., 2])) - 0.01
        out[..., 2] -= shift
    names = [trc.names[i] for i in keep] + list(aug.marker_names)
    write_trc(args.out, names, out, trc.rate_hz, up=up, units=trc.units, start_frame=int(trc.frame_numbers[0]))
    flagged = int(np.sum(~np.all(np.isfinite(markers), axis=(1, 2))))
    print(
        f"wrote {args.out}: {trc.num_frames} frames, {len(keep)} input points + {len(aug.marker_names)} markers "
        f"({up.upper()}-up, {trc.units}; {trc.rate_hz:g} Hz input, "
        + (f"{substeps} LSTM step(s) per frame)" if stride == 1 else f"1 LSTM step per {stride} frames)")
        + (f", replacing {replaced} input markers of the same names" if replaced else "")
        + (f", {flagged} frames flagged (missing keypoints: NaN markers)" if flagged else "")
        + (f", shifted down {shift * 1e3:.1f} mm (feet on floor)" if args.feet_on_floor else "")
    )
    return 0
