"""``humar live``: cameras (OpenCV indices), videos played at their own frame rate, or OpenPose-style
JSON replayed at ``--rate`` -> pose stage -> fused step -> labels over UDP, in real time.

A terminal status line shows the frame rate, latencies, dropped frames and the current labels;
Ctrl-C stops cleanly and prints per-stage latency statistics (``--summary`` writes them as JSON,
``--log`` a per-frame CSV). See ``docs/pipeline.md`` ("Live") and ``docs/udp.md``.
"""

from __future__ import annotations

import argparse
import sys

from humar_jax.commands._world import add_world_arguments, world_options


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--calib", required=True, metavar="CALIB", help="calibration file (as `humar run`)")
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--cams", nargs="+", type=int, metavar="N", help="OpenCV camera indices, calibration order")
    src.add_argument("--video", nargs="+", metavar="VIDEO", help="videos played as cameras at their own frame rate")
    src.add_argument("--pose", nargs="+", metavar="DIR", help="OpenPose-style JSON folders replayed at --rate")
    parser.add_argument("--height", type=float, required=True, help="subject stature, metres")
    parser.add_argument("--mass", type=float, required=True, help="subject mass, kg")
    parser.add_argument("--udp", metavar="HOST:PORT", default=None, help="send every frame's labels here (docs/udp.md)")
    parser.add_argument("--recognizer", default="default", metavar="CKPT", help="recogniser checkpoint (default: shipped)")
    parser.add_argument("--cameras", metavar="LIST", default=None, help="use only these cameras of --calib (as `humar run`)")
    parser.add_argument("--rate", type=float, default=None,
                        help="frame rate, Hz: required with --pose and with --cams (cameras' own rates are unreliable)")
    parser.add_argument("--skeleton", default="halpe26", help="keypoint set of --pose JSON (default halpe26)")
    parser.add_argument("--backend", choices=("blazepose", "rtmpose"), default="blazepose", help="2D pose model")
    parser.add_argument("--pose-model", metavar="ONNX", default=None, help="RTMPose .onnx for --backend rtmpose")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds (default: until "
                                                                     "the sources end or Ctrl-C)")
    parser.add_argument("--calibration-s", type=float, default=1.5, help="standing window to calibrate on, s")
    parser.add_argument("--vote-s", type=float, default=2.0, help="vote buffer length, s (the paper: 2)")
    parser.add_argument("--vote-threshold", type=float, default=0.5, help="share of the buffer a label must fill")
    parser.add_argument("--reproj-threshold", type=float, default=None,
                        help="px, view exclusion (default: 15 for --pose, 30 for images, as `humar run`)")
    parser.add_argument("--log", metavar="OUT.csv", default=None, help="write a per-frame-set CSV at the end")
    parser.add_argument("--summary", metavar="OUT.json", default=None, help="write the run's statistics as JSON")
    parser.add_argument("--quiet", action="store_true", help="no status line")
    parser.add_argument("--units", choices=("m", "cm", "mm"), default=None, help="calibration translation units")
    add_world_arguments(parser)
    parser.set_defaults(func=run)


def _check(args) -> None:
    from humar_jax.errors import ConfigError
    from humar_jax.pose.estimate import check_backend
    from humar_jax.validate import check_positive_or_inf, check_range, check_rate_hz, check_subject

    check_subject(args.height, args.mass)
    if (args.pose or args.cams) and args.rate is None:
        raise ConfigError(f"{'--pose' if args.pose else '--cams'} needs the frame rate: give --rate HZ")
    if args.rate is not None:
        check_rate_hz("--rate", args.rate)
    if args.duration is not None:
        check_range("--duration", args.duration, 0.1, 7 * 24 * 3600.0)
    check_range("--calibration-s", args.calibration_s, 0.1, 30.0)
    check_range("--vote-s", args.vote_s, 0.1, 60.0)
    check_range("--vote-threshold", args.vote_threshold, 0.0, 0.99)
    if args.reproj_threshold is not None:
        check_positive_or_inf("--reproj-threshold", args.reproj_threshold)
    if not args.pose:
        check_backend(args.backend, args.pose_model)
    if args.udp:
        from humar_jax.io.udp import parse_address

        parse_address(args.udp)


def _sources(args, rig):
    """(per view: a frame iterator, rate Hz)."""
    from humar_jax.errors import ConfigError
    from humar_jax.pipeline.live import capture_frames

    if args.pose:
        from humar_jax.pipeline.offline import read_json_folders

        rec = read_json_folders(args.pose, args.skeleton, args.rate)
        if rec.num_views != rig.num_views:
            raise ConfigError(f"{rec.num_views} --pose folders for the {rig.num_views} cameras of the calibration")

        def replay(v):
            for t in range(rec.num_frames):
                yield t, float(rec.time_s[t]), (rec.uv_px[t, v], rec.conf[t, v])

        return [replay(v) for v in range(rec.num_views)], args.rate
    items = args.video or args.cams
    if len(items) != rig.num_views:
        raise ConfigError(f"{len(items)} {'videos' if args.video else 'cameras'} for the {rig.num_views} cameras of "
                          "the calibration; give one per camera, in calibration order (or choose with --cameras)")
    if args.video:
        from humar_jax.pose.video import VideoSet

        vs = VideoSet(args.video)  # checks every file opens, reads its rate
        rate = args.rate or max(vs.fps)
        vs.close()
        return [capture_frames(p) for p in args.video], rate
    return [capture_frames(int(i)) for i in args.cams], args.rate


def run(args: argparse.Namespace) -> int:
    import threading
    import time

    import numpy as np

    from humar_jax import interrupts
    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.camera.io import read_calibration_world
    from humar_jax.pipeline import live as L
    from humar_jax.pipeline import state as ST
    from humar_jax.recognition import checkpoint
    from humar_jax.safe_io import check_outputs
    from humar_jax.triangulation import TriangulationConfig

    _check(args)
    check_outputs({"--calib": args.calib, "--video": args.video, "--pose": args.pose},
                  {"--log": args.log, "--summary": args.summary}, input_folders={"--pose": args.pose})
    rig, _ = read_calibration_world(args.calib, units=args.units, world=world_options(args))
    if args.cameras is not None:
        rig = rig.subset(args.cameras, min_cameras=2, source=args.calib, option="--cameras")
    sources, rate = _sources(args, rig)
    rec = checkpoint.load(args.recognizer)
    reproj = args.reproj_threshold if args.reproj_threshold is not None else (15.0 if args.pose else 30.0)
    config = ST.make_config(rec, rate, calibration_s=args.calibration_s, vote_s=args.vote_s,
                            vote_threshold=args.vote_threshold,
                            triangulation=TriangulationConfig(min_confidence=0.3, max_reproj_px=reproj))
    params = ST.make_params(rec, rig, load_augmenter())
    state = ST.init_state(params, config, args.height, args.mass)
    estimator = None
    if not args.pose:
        from humar_jax.pose.estimate import PoseEstimator

        estimator = PoseEstimator(args.backend, rig.num_views, args.pose_model)
    ready_s = L.warm_up(params, config, state, rig.num_views)
    print(f"ready in {ready_s:.1f} s (fused step compiled or loaded from the cache); {rig.num_views} views at "
          f"{rate:g} Hz; stand still for {args.calibration_s:g} s to calibrate", file=sys.stderr)
    sender = None
    if args.udp:
        from humar_jax.io.udp import ActionSender, parse_address

        sender = ActionSender(*parse_address(args.udp))
    groups = rec.spec.groups
    log_rows = []
    wall0 = time.time_ns() - int(time.perf_counter() * 1e9)  # perf_counter -> wall-clock ns

    def on_frame(i, t_s, out, flags):
        label, frame_label = np.asarray(out.label), np.asarray(out.frame_label)
        if sender is not None:
            from humar_jax.io.udp import GroupResult

            res = [GroupResult(g.name, int(label[k]), int(frame_label[k]),
                               np.nan_to_num(np.asarray(out.probs[k], np.float32), nan=0.0)) for k, g in enumerate(groups)]
            sender.send(res, wall0 + int(t_s * 1e9), flags)
        if args.log:
            log_rows.append((i, t_s, flags, [int(x) for x in label], [int(x) for x in frame_label]))

    stop = threading.Event()
    cv = threading.Condition()
    boxes = [L.Mailbox(cv) for _ in sources]
    t0 = time.perf_counter() + 0.2
    producers = [L.Producer(b, s, t0, stop, name=f"camera {v}") for v, (b, s) in enumerate(zip(boxes, sources))]
    loop = L.LiveLoop(params, config, state, boxes, cv, estimator, on_frame)
    last_print = [0.0]

    def tick(lp):
        now = time.perf_counter()
        if args.quiet or now - last_print[0] < 0.5 or not lp.stats.sets:
            return
        last_print[0] = now
        s = lp.stats.samples
        names = " ".join(f"{g.name}: {g.class_names[int(v.confirmed)] if int(v.confirmed) >= 0 else '-'}"
                         for g, v in zip(groups, lp.state.votes))
        fps = lp.stats.sets / max(now - t0, 1e-9)
        print(f"\r{lp.stats.sets} sets {fps:.1f}/s | step {np.median(s['step'][-30:]):.1f} ms, pose "
              f"{np.median(s['pose'][-30:]):.1f} ms, end-to-end {np.median(s['end_to_end'][-30:]):.0f} ms | dropped "
              f"{sum(b.dropped for b in boxes)} | {'calibrating' if not bool(lp.state.calibrated) else names}   ",
              end="", file=sys.stderr, flush=True)

    for p in producers:
        p.start()
    how = "sources ended"
    try:
        loop.run(stop, args.duration, tick)
        if args.duration is not None and not all(b.finished for b in boxes):
            how = f"--duration {args.duration:g} s"
    except KeyboardInterrupt:
        how = "Ctrl-C"
    finally:
        stop.set()
        for p in producers:
            p.join(timeout=2.0)
        if sender is not None:
            sender.close()
        if estimator is not None:
            estimator.close()
    errors = [p.error for p in producers if p.error is not None]
    if not args.quiet:
        print(file=sys.stderr)
    summary = dict(stopped_by=how, rate_hz=rate, views=rig.num_views, latency_ms=loop.stats.latency(),
                   flags=loop.stats.flags, calibrated_at_set=loop.stats.calibrated_at,
                   calibration_tries=loop.stats.calibration_tries, ready_s=ready_s, **loop.counters(),
                   udp=None if sender is None else dict(sent=sender.sent, failed=sender.failed),
                   source_errors=[f"{type(e).__name__}: {e}" for e in errors])
    _write(args, summary, log_rows, groups)
    interrupts.done()
    lat = summary["latency_ms"]
    print(f"stopped ({how}): {loop.stats.sets} frame sets, dropped {sum(summary['dropped'])}, out of order "
          f"{sum(summary['out_of_order'])}; " + (", ".join(f"{k} p50 {v['p50']:.1f} / p95 {v['p95']:.1f} ms"
                                                        for k, v in lat.items()) or "no frame processed"))
    if summary["flags"]:
        print("  flags: " + ", ".join(f"{k} {v}" for k, v in summary["flags"].items()))
    if loop.stats.calibrated_at is None:
        tried = loop.stats.calibration_tries
        print("  the subject was never calibrated" + (f": {tried[-1]}" if tried else " (too few frames)"))
    for e in summary["source_errors"]:
        print(f"warning: a camera stopped with {e}", file=sys.stderr)
    return 0


def _write(args, summary, rows, groups) -> None:
    import csv
    import json

    from humar_jax.safe_io import atomic_write

    if args.summary:
        with atomic_write(args.summary) as fh:
            json.dump(summary, fh, indent=1)
    if args.log:
        with atomic_write(args.log, newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["set", "t_s", "flags"] + [f"{g.name}_{k}" for g in groups for k in ("label", "frame_label")])
            for i, t, flags, lab, fl in rows:
                w.writerow([i, f"{t:.4f}", flags] + [x for k in range(len(groups))
                                                     for x in (groups[k].class_names[lab[k]] if lab[k] >= 0 else "",
                                                               groups[k].class_names[fl[k]] if fl[k] >= 0 else "")])
