"""``humar triangulate``: OpenPose-style JSON folders (one per camera) + calibration -> 3D TRC (and CSV).

Reproduces Pose2Sim's triangulation step (likelihood-weighted DLT, camera exclusion above a
reprojection threshold, gap interpolation) with its defaults, marker names and order, and its Y-up
TRC convention. See ``docs/triangulation.md``.
"""

from __future__ import annotations

import argparse
import sys
import warnings

#: Frames triangulated per jitted call (the last chunk is padded, so one compilation serves all).
CHUNK_FRAMES = 256


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--calib", required=True, metavar="CALIB",
                        help="calibration file (.toml Pose2Sim, .qca.txt, .yml/.xml OpenCV, Panoptic .json)")
    parser.add_argument("--pose", required=True, nargs="+", metavar="DIR",
                        help="one folder of OpenPose JSON files per camera, in calibration order")
    parser.add_argument("--skeleton", default="body25b", help="keypoint set of the JSON files (default body25b)")
    parser.add_argument("--out", required=True, metavar="OUT.trc", help="output TRC file")
    parser.add_argument("--csv", metavar="OUT.csv", help="also write a per-frame CSV (world Z-up, m, valid, reprojection px)")
    parser.add_argument("--person", type=int, default=0, help="index in each file's 'people' list (default 0)")
    parser.add_argument("--units", choices=("m", "cm", "mm"), default=None,
                        help="length unit of the calibration translations (default: metres, a millimetre file is refused)")
    parser.add_argument("--up", choices=("y", "z"), default="y", help="TRC axis convention (default y, as Pose2Sim/OpenSim)")
    parser.add_argument("--rate", type=float, default=60.0, help="frame rate of the TRC, Hz (default 60, Pose2Sim's fallback)")
    g = parser.add_argument_group("triangulation (Pose2Sim [triangulation] settings and defaults)")
    g.add_argument("--likelihood-threshold", type=float, default=0.3,
                   help="views with a keypoint confidence below this are ignored (default 0.3)")
    g.add_argument("--reproj-threshold", type=float, default=15.0,
                   help="px; above this mean reprojection error cameras are excluded (default 15; 'inf' disables)")
    g.add_argument("--min-cameras", type=int, default=2, help="fewest cameras per point (default 2)")
    g.add_argument("--interpolation", default="cubic", choices=("linear", "slinear", "quadratic", "cubic", "none"),
                   help="interpolation of missing frames (default cubic)")
    g.add_argument("--interp-max-gap", type=int, default=10,
                   help="interpolate gaps of at most this many frames (default 10)")
    g.add_argument("--undistort", action="store_true", help="undistort the pixels before triangulating")
    g.add_argument("--refine-steps", type=int, default=0,
                   help="Gauss-Newton steps on the reprojection error with distortion (default 0 = Pose2Sim)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from humar_jax import skeletons
    from humar_jax.calib_io import read_calibration
    from humar_jax.data import openpose_json
    from humar_jax.data.trc import write_trc
    from humar_jax.errors import ConfigError, InputFileError
    from humar_jax.triangulation import TriangulationConfig, fill_gaps, triangulate

    try:
        skel = skeletons.get(args.skeleton)
    except KeyError as exc:
        raise ConfigError(str(exc.args[0])) from None
    if args.rate <= 0:
        raise ConfigError(f"--rate must be positive, got {args.rate}")
    if args.min_cameras < 2:
        raise ConfigError(f"--min-cameras must be >= 2, got {args.min_cameras}")
    if args.interp_max_gap < 0:
        raise ConfigError(f"--interp-max-gap must be >= 0, got {args.interp_max_gap}")
    if not args.likelihood_threshold >= 0:
        raise ConfigError(f"--likelihood-threshold must be >= 0, got {args.likelihood_threshold}")
    if not args.reproj_threshold > 0:
        raise ConfigError(f"--reproj-threshold must be positive, got {args.reproj_threshold}")

    rig = read_calibration(args.calib, units=args.units)
    V = rig.num_views
    if len(args.pose) != V:
        raise ConfigError(f"{args.calib} holds {V} cameras ({', '.join(rig.names)}) but {len(args.pose)} pose "
                          "folders were given; give one --pose folder per camera, in calibration order")
    if args.min_cameras > V:
        raise ConfigError(f"--min-cameras {args.min_cameras} is more than the {V} cameras of {args.calib}")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seq = openpose_json.read_cameras(args.pose, person=args.person, num_keypoints=skel.size)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)

    kp = seq.keypoints  # (T, V, K, 3)
    T = kp.shape[0]
    sel = skel.indices(skel.trc_order)
    uv = kp[:, :, sel, :2]
    conf = kp[:, :, sel, 2]
    config = TriangulationConfig(min_confidence=args.likelihood_threshold, max_reproj_px=args.reproj_threshold,
                                 min_views=args.min_cameras, refine_steps=args.refine_steps,
                                 undistort=args.undistort)
    parts = []
    for start in range(0, T, CHUNK_FRAMES):
        stop = min(start + CHUNK_FRAMES, T)
        pad = CHUNK_FRAMES - (stop - start) if T > CHUNK_FRAMES else 0
        u = np.pad(uv[start:stop], ((0, pad), (0, 0), (0, 0), (0, 0)), constant_values=np.nan)
        c = np.pad(conf[start:stop], ((0, pad), (0, 0), (0, 0)))
        res = triangulate(rig, u, c, config)
        parts.append({k: np.asarray(getattr(res, k))[: stop - start]
                      for k in ("p_world_m", "valid", "reproj_px", "views_used")})
    p = np.concatenate([q["p_world_m"] for q in parts]).astype(float)
    valid = np.concatenate([q["valid"] for q in parts])
    reproj = np.concatenate([q["reproj_px"] for q in parts]).astype(float)
    used = np.concatenate([q["views_used"] for q in parts])  # (T, M, V)

    p_out, interpolated = fill_gaps(p, args.interpolation, args.interp_max_gap)
    names = list(skel.trc_order)
    try:
        write_trc(args.out, names, p_out, args.rate, up=args.up, units="m",
                  start_frame=int(seq.frame_numbers[0]) + 1)
        if args.csv:
            from humar_jax.data.csv_io import KeypointTable, write_keypoints_csv

            frames = seq.frame_numbers + 1
            write_keypoints_csv(args.csv, KeypointTable(
                names=tuple(names), frame_numbers=frames, time_s=frames / args.rate, p_world_m=p,
                valid=valid, reproj_px=reproj))  # the per-frame triangulation, before interpolation
    except OSError as exc:
        raise InputFileError(f"cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None

    M = len(names)
    n_pts = T * M
    excluded = ((~used) & valid[..., None]).sum(axis=(0, 1))  # per camera, among triangulated points
    print(f"triangulated {T} frames x {M} keypoints from {V} cameras ({', '.join(rig.names)})")
    print(f"  triangulated: {100.0 * valid.sum() / n_pts:.1f}% of points; after {args.interpolation} "
          f"interpolation of gaps <= {args.interp_max_gap} frames: {100.0 * np.isfinite(p_out).all(-1).sum() / n_pts:.1f}% "
          f"({int(interpolated.sum())} filled)")
    if valid.any():
        print(f"  mean reprojection error: {np.nanmean(reproj[valid]):.2f} px; views used per point: "
              f"{used[valid].sum(-1).mean():.2f} of {V}")
        print("  points each camera was excluded from (low confidence or reprojection error): "
              + ", ".join(f"{n} {100.0 * e / valid.sum():.1f}%" for n, e in zip(rig.names, excluded)))
    print(f"  wrote {args.out}" + (f" and {args.csv}" if args.csv else ""))
    return 0
