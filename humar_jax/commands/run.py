"""``humar run``: a recording (synchronised videos, or OpenPose-style JSON folders) + calibration ->
3D keypoints, augmented markers, joint angles and action labels, through the fused step.

Writes into a new folder ``--out``: ``<name>.trc`` (Halpe-26 keypoints), ``<name>_LSTM.trc``
(keypoints + the augmenter's markers, as Pose2Sim names it), ``<name>.mot`` (angles, OpenSim),
``<name>_labels.csv`` (per frame: flags, frame and voted labels), ``summary.json``, ``summary.png``
and, with ``--video``, ``pose/`` (the 2D keypoints as OpenPose JSON and a contact sheet). See
``docs/pipeline.md``.
"""

from __future__ import annotations

import argparse

from humar_jax.commands._world import add_world_arguments, world_options


#: Default view-exclusion threshold on BlazePose keypoints from --video, px. On the Pose2Sim demo's
#: four videos (docs/pipeline.md): 15 px -> 97 % of frames, median 51 mm, p95 121 mm to Pose2Sim's TRC;
#: 30 px -> 99 %, 49 mm, 103 mm; inf -> 100 %, 50 mm, 104 mm (two cameras: 53 % / 91 % / 99 % of frames).
VIDEO_REPROJ_PX = 30.0


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--calib", required=True, metavar="CALIB",
                        help="calibration file (.toml Pose2Sim, .qca.txt, .yml/.xml OpenCV, Panoptic .json)")
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", nargs="+", metavar="VIDEO", help="one synchronised video per camera, calibration order")
    src.add_argument("--pose", nargs="+", metavar="DIR", help="one folder of OpenPose-style JSON per camera")
    st = parser.add_mutually_exclusive_group()
    st.add_argument("--static-video", nargs="+", metavar="VIDEO",
                    help="a static (standing) trial's videos to calibrate the subject on (default: the recording's "
                         "own first --calibration-s seconds, the paper's standing start)")
    st.add_argument("--static-pose", nargs="+", metavar="DIR", help="a static trial's JSON folders (as --static-video)")
    parser.add_argument("--height", type=float, required=True, help="subject stature, metres (e.g. 1.72)")
    parser.add_argument("--mass", type=float, required=True, help="subject mass, kg (e.g. 70)")
    parser.add_argument("--out", required=True, metavar="DIR", help="new (or empty) output folder")
    parser.add_argument("--name", default=None, help="file stem of the outputs (default: the --out folder's name)")
    parser.add_argument("--recognizer", default="default", metavar="CKPT",
                        help="recogniser checkpoint (`humar train`; default: the one shipped, trained on HUMAR-S)")
    parser.add_argument("--cameras", metavar="LIST", default=None,
                        help="use only these cameras of --calib (names or 0-based indices, comma separated, >= 2); "
                             "give one --video/--pose per chosen camera")
    j = parser.add_argument_group("JSON input (--pose, --static-pose)")
    j.add_argument("--skeleton", default="halpe26",
                   help="keypoint set of the JSON files: halpe26 (`humar pose`, default), body25b (Pose2Sim's "
                        "OpenPose), coco17")
    j.add_argument("--rate", type=float, default=None, help="frame rate of the JSON frames, Hz (required with --pose)")
    j.add_argument("--person", type=int, default=0, help="index in each file's 'people' list (default 0)")
    v = parser.add_argument_group("video input (--video, --static-video)")
    v.add_argument("--backend", choices=("blazepose", "rtmpose"), default="blazepose",
                   help="2D pose model (default blazepose: `humar pose install`)")
    v.add_argument("--pose-model", metavar="ONNX", default=None, help="RTMPose .onnx for --backend rtmpose")
    v.add_argument("--frames", type=int, default=0, help="stop after this many frame sets (default 0: all)")
    v.add_argument("--no-overlay", action="store_true",
                   help="skip overlay.mp4 (the views side by side: detections, reprojected 3D keypoints, labels)")
    p = parser.add_argument_group("pipeline")
    p.add_argument("--calibration-s", type=float, default=1.5, help="standing window the subject is calibrated on, s")
    p.add_argument("--search-s", type=float, default=10.0,
                   help="latest start of the calibration window when the first does not calibrate, s (default 10)")
    p.add_argument("--vote-s", type=float, default=2.0, help="vote buffer length, s (the paper: 2)")
    p.add_argument("--vote-threshold", type=float, default=0.5, help="share of the buffer a label must fill (0.5)")
    p.add_argument("--likelihood-threshold", type=float, default=0.3,
                   help="views with a keypoint confidence below this are ignored (default 0.3, Pose2Sim's)")
    p.add_argument("--reproj-threshold", type=float, default=None,
                   help="px; cameras are excluded above this mean reprojection error (inf: off). Default: 15 "
                        f"(Pose2Sim's) for --pose, {VIDEO_REPROJ_PX:g} for --video: BlazePose's points disagree more "
                        "between views (docs/pipeline.md)")
    parser.add_argument("--units", choices=("m", "cm", "mm"), default=None, help="calibration translation units")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_world_arguments(parser)
    parser.set_defaults(func=run)


def _check_args(args) -> None:
    from humar_jax.errors import ConfigError
    from humar_jax.validate import check_count, check_positive_or_inf, check_range, check_rate_hz, check_subject

    check_subject(args.height, args.mass)
    check_count("--person", args.person, 0, 10_000)
    check_count("--frames", args.frames, 0, 10_000_000)
    check_range("--calibration-s", args.calibration_s, 0.1, 30.0)
    check_range("--search-s", args.search_s, 0.0, 3600.0)
    check_range("--vote-s", args.vote_s, 0.1, 60.0)
    check_range("--vote-threshold", args.vote_threshold, 0.0, 0.99)
    check_range("--likelihood-threshold", args.likelihood_threshold, 0.0, 1.0, "keypoint confidences are in [0, 1]")
    if args.reproj_threshold is None:
        args.reproj_threshold = VIDEO_REPROJ_PX if args.video else 15.0
    check_positive_or_inf("--reproj-threshold", args.reproj_threshold)
    if args.pose or args.static_pose:
        if args.rate is None:
            raise ConfigError("--pose (JSON) frames carry no time: give their frame rate with --rate HZ")
        check_rate_hz("--rate", args.rate)
    if args.video and args.static_pose or args.pose and args.static_video:
        raise ConfigError("give the static trial the same kind of input as the recording (--video with "
                          "--static-video, --pose with --static-pose)")


def _read_videos(videos, args, folder, desc):
    from humar_jax.pipeline.offline import from_pose_run
    from humar_jax.pose.estimate import PoseEstimator, check_backend
    from humar_jax.pose.run import estimate_videos
    from humar_jax.pose.video import VideoSet

    check_backend(args.backend, args.pose_model)
    vs = VideoSet(videos)
    est = None
    try:
        est = PoseEstimator(args.backend, len(vs.names), args.pose_model)
        folder.mkdir(parents=True)
        res = estimate_videos(vs, est, folder, args.frames, progress=not args.no_progress, desc=desc, sources=videos)
    finally:
        vs.close()
        if est is not None:
            est.close()
    return from_pose_run(res)


def _write_overlay(path, videos, rig, recording, out, spec, no_progress: bool) -> None:
    """``overlay.mp4``: the run's frame sets decoded again, detections and reprojected keypoints drawn."""
    import numpy as np
    from tqdm import tqdm

    from humar_jax.camera.model import project
    from humar_jax.pipeline.outputs import flag_names
    from humar_jax.pose.overlay import notes, write_overlay
    from humar_jax.pose.video import VideoSet, prefetch

    uv, depth = project(rig, np.nan_to_num(np.asarray(out.kp_world_m, np.float32), nan=0.0))  # (T, 26, V, 2)
    shown = np.asarray(out.kp_valid)[..., None] & (np.asarray(depth) > 0)  # (T, 26, V): not behind a camera
    uv = np.where(shown[..., None], np.asarray(uv), np.nan).swapaxes(1, 2)
    view_notes, frame_notes = notes(out, spec, recording.time_s, flag_names)
    vs = VideoSet(videos)
    try:
        frames = tqdm(prefetch(vs.frames(recording.num_frames)), total=recording.num_frames, unit="frame",
                      desc="overlay", leave=False, disable=True if no_progress else None)
        write_overlay(path, frames, vs.names, recording.uv_px, recording.conf, uv, view_notes, frame_notes,
                      recording.rate_hz)
    finally:
        vs.close()


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from tqdm import tqdm

    from humar_jax import interrupts
    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.camera.io import read_calibration_world
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline import offline as OFF
    from humar_jax.pipeline import outputs as OUT
    from humar_jax.pipeline import state as ST
    from humar_jax.recognition import checkpoint
    from humar_jax.safe_io import check_new_folder, check_outputs, staged_folder
    from humar_jax.triangulation import TriangulationConfig

    _check_args(args)
    inputs = {"--calib": args.calib, "--video": args.video, "--pose": args.pose, "--static-video": args.static_video,
              "--static-pose": args.static_pose}
    out_dir = check_new_folder(args.out)  # absent or empty: it holds no input and replaces nothing
    check_outputs({k: v for k, v in inputs.items() if v}, {"--out": out_dir / "summary.json"},
                  input_folders={k: v for k, v in inputs.items() if v and k.endswith("pose")})
    rig, _ = read_calibration_world(args.calib, units=args.units, world=world_options(args))
    if args.cameras is not None:
        rig = rig.subset(args.cameras, min_cameras=2, source=args.calib, option="--cameras")
    rec = checkpoint.load(args.recognizer)
    aug = load_augmenter()
    stem = args.name or out_dir.name
    with staged_folder(out_dir) as tmp:
        t0 = time.perf_counter()
        if args.video:
            recording = _read_videos(args.video, args, tmp / "pose", "pose")
            static = _read_videos(args.static_video, args, tmp / "static_pose", "static pose") if args.static_video else None
        else:
            recording = OFF.read_json_folders(args.pose, args.skeleton, args.rate, args.person)
            static = OFF.read_json_folders(args.static_pose, args.skeleton, args.rate, args.person) if args.static_pose else None
        OFF.check_views(recording, rig, "the recording")
        if static is not None:
            OFF.check_views(static, rig, "the static trial")
        pose_s = time.perf_counter() - t0
        tri = TriangulationConfig(min_confidence=args.likelihood_threshold, max_reproj_px=args.reproj_threshold)
        config = ST.make_config(rec, recording.rate_hz, calibration_s=args.calibration_s, vote_s=args.vote_s,
                                vote_threshold=args.vote_threshold, triangulation=tri)
        params = ST.make_params(rec, rig, aug)
        state = ST.init_state(params, config, args.height, args.mass)
        t1 = time.perf_counter()
        body = None
        if static is not None:
            body = OFF.calibrate_on(params, config, static, args.height, args.mass)
        with tqdm(total=recording.num_frames, unit="frame", desc="fused step", leave=False,
                  disable=True if args.no_progress else None) as bar:
            interrupts.checkpoint()
            out, window = FU.run_sequence(params, state, recording.uv_px, recording.conf, recording.time_s, config,
                                          search_s=args.search_s, body=body, on_chunk=bar.update)
        seconds = time.perf_counter() - t1
        how = ("the static trial" if static is not None else
               f"frames {window[0]}-{window[1] - 1} of the recording")
        s = OUT.write_all(tmp, stem, out, recording, rec.spec, config, window, seconds,
                          f"{stem}: {recording.num_frames} frames, {recording.num_views} views at {recording.rate_hz:g} Hz; "
                          f"subject calibrated on {how}",
                          extra=dict(pose_seconds=pose_s))
        if args.video and not args.no_overlay:
            _write_overlay(tmp / "overlay.mp4", args.video, rig, recording, out, rec.spec, args.no_progress)
    interrupts.done()
    med = s["ik_rms_mm"]["median"]
    print(f"wrote {out_dir}: {s['frames']} frames from {s['views']} views at {recording.rate_hz:g} Hz; subject "
          f"calibrated on {how}; keypoints triangulated {100 * s['points_triangulated']:.1f}%; IK marker RMS median "
          f"{'n/a' if med is None else f'{med:.1f} mm'}; fused step {s['ms_per_frame']:.1f} ms/frame (compilation "
          f"included); check {Path(out_dir) / 'summary.png'}" +
          (f" and {Path(out_dir) / 'overlay.mp4'}" if args.video and not args.no_overlay else ""))
    for g, d in s["labels"].items():
        top = sorted(d["confirmed_frames"].items(), key=lambda kv: -kv[1])[:4]
        print(f"  {g}: " + (", ".join(f"{k} {v}" for k, v in top) if top else "no label confirmed"))
    return 0
