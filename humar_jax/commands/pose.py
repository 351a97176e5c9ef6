"""``humar pose``: 2D keypoints from synchronised videos, written as OpenPose-style JSON (one folder
per camera, Pose2Sim can read it) with a contact sheet to check by eye; ``humar pose install``:
MediaPipe's BlazePose models into the user cache, through pip only (``docs/pose.md``)."""

from __future__ import annotations

import argparse

EPILOG = ("exit status: 0 done; 2 refused (a video that cannot be read, a bad option, an output folder that is not "
          "new or empty, no models installed: one 'error:' line, nothing written); 130 interrupted (nothing written)")


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = ("2D pose on synchronised videos -> OpenPose-style JSON per camera + contact sheet; "
                          "`humar pose install`: fetch MediaPipe's BlazePose models through pip")
    parser.add_argument("action", nargs="?", choices=("install",), help="install: fetch the BlazePose models")
    parser.add_argument("--video", nargs="+", metavar="V", help="one video per camera (frames paired by timestamp)")
    parser.add_argument("--out", help="output folder (created; must be new or empty)")
    parser.add_argument("--backend", choices=("blazepose", "rtmpose"), default="blazepose",
                        help="blazepose (default: MediaPipe's models, `humar pose install`) or rtmpose (--pose-model)")
    parser.add_argument("--pose-model", help="rtmpose: your Halpe-26 or COCO-17 RTMPose .onnx")
    parser.add_argument("--frames", type=int, default=0, help="stop after N frame sets (default 0: all)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--from", dest="source", help="install: the mediapipe-0.10.14 wheel, a folder holding it, "
                        "or one holding the two .tflite files (offline)")
    parser.add_argument("--dir", help="install: where to (default: $HUMAR_CACHE/blazepose)")
    parser.epilog = EPILOG
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from humar_jax.errors import ConfigError

    if args.action == "install":
        if args.video or args.out:
            raise ConfigError("`humar pose install` takes --from and --dir only")
        return run_install(args)
    if args.source or args.dir:
        raise ConfigError("--from and --dir are options of `humar pose install`")
    if not args.video or not args.out:
        raise ConfigError("give --video V1 [V2 ...] and --out DIR (or `humar pose install`)")
    return run_videos(args)


def run_install(args: argparse.Namespace) -> int:
    from humar_jax import interrupts
    from humar_jax.pose.blazepose_models import install_models, installed_models

    root = install_models(args.source, args.dir)
    interrupts.done()
    files = installed_models(root)
    print(f"installed MediaPipe's BlazePose models in {root}: " + ", ".join(files))
    return 0


def run_videos(args: argparse.Namespace) -> int:
    from humar_jax import interrupts
    from humar_jax.errors import ConfigError
    from humar_jax.pose.run import estimate_videos
    from humar_jax.pose.estimate import PoseEstimator, check_backend
    from humar_jax.pose.video import VideoSet
    from humar_jax.safe_io import check_new_folder, staged_folder
    from humar_jax.validate import check_count

    check_count("--frames", args.frames, 0, 10_000_000)
    check_backend(args.backend, args.pose_model)
    out = check_new_folder(args.out)
    videos = VideoSet(args.video)
    names = videos.names
    if len(set(names)) != len(names):
        raise ConfigError(f"two videos share the name {names}: each camera's folder is named after its file")
    est = PoseEstimator(args.backend, len(names), args.pose_model)
    try:
        with staged_folder(out) as tmp:
            summary = estimate_videos(videos, est, tmp, args.frames, progress=not args.no_progress,
                                      sources=args.video)
    finally:
        videos.close()
        est.close()
    interrupts.done()
    found = summary["frames_with_a_person"]
    print(f"wrote {out}: {summary['frames']} frame sets from {len(names)} cameras "
          f"({', '.join(f'{n} {k}' for n, k in found.items())} with a person), {summary['ms_per_frame_set']:.0f} ms per "
          f"set ({args.backend}); check {out / 'contact_sheet.png'}")
    return 0
