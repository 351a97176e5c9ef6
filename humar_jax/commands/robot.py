"""``humar robot``: the robot process. Receives the recogniser's UDP datagrams (``humar live --udp``,
docs/udp.md), decodes labels into drawing commands and runs the simulated KUKA pen in C MuJoCo in
real time (:mod:`humar_jax.robot.server`; docs/robot.md, "The robot process"). Ctrl-C (or
``--duration``) stops it, writes the log, the ink trace and the board's PNG and prints a summary."""

from __future__ import annotations

import argparse

EPILOG = ("exit status: 0 stopped (--duration, Ctrl-C or the viewer closed; outputs written); 2 refused (bad "
          "option, address in use); 130 a second Ctrl-C while writing (nothing replaced)")


def register(parser: argparse.ArgumentParser) -> None:
    parser.epilog = EPILOG
    parser.add_argument("--udp-port", type=int, required=True, metavar="P",
                        help="UDP port to receive the datagrams on (0: any free port, printed)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; 0.0.0.0: every interface)")
    parser.add_argument("--decoder", choices=("vote", "cusum", "hmm"), default="vote",
                        help="label decoder: the paper's vote buffer (default), the CUSUM or the HMM forward filter "
                        "(docs/robot.md)")
    parser.add_argument("--vote-s", type=float, default=2.0, help="vote buffer length, s (the paper: 2)")
    parser.add_argument("--vote-threshold", type=float, default=0.5, help="share of the buffer a label must exceed (0.5)")
    parser.add_argument("--cusum-threshold", type=float, default=8.0, help="CUSUM threshold, nats (recommended 8)")
    parser.add_argument("--cusum-clip", type=float, default=2.0, help="CUSUM evidence clip per frame, nats (2)")
    parser.add_argument("--cusum-drift", type=float, default=0.0, help="CUSUM drift per frame, nats (0)")
    parser.add_argument("--cusum-refractory", type=float, default=0.5,
                        help="least time between confirmations, s (0.5; the HMM's too)")
    parser.add_argument("--hmm-threshold", type=float, default=0.99, help="HMM posterior that confirms (0.99)")
    parser.add_argument("--hmm-switch-rate", type=float, default=1.0, help="HMM class switches per second (1)")
    parser.add_argument("--hmm-temperature", type=float, default=1.0, help="HMM likelihood exponent (1)")
    parser.add_argument("--hmm-floor", type=float, default=0.06, help="HMM probability floor (0.06)")
    parser.add_argument("--frame-rate", type=float, default=10.0,
                        help="the sender's frame rate, Hz: one datagram is one decoder frame (default 10)")
    parser.add_argument("--commands", metavar="FILE.json", default=None,
                        help='label -> command mapping, e.g. {"walking": "PEN_UP"} (default: the paper\'s)')
    parser.add_argument("--hold-s", type=float, default=0.5, help="silence after which the robot holds, s (0.5)")
    parser.add_argument("--pause-s", type=float, default=2.0, help="silence after which it pauses, s (2)")
    parser.add_argument("--ignore-flags", default=None, metavar="LIST",
                        help="datagram flags whose frames are not decoded (comma list, or 'none'; default "
                        "calibrating,recognizer_warming,person_lost)")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    parser.add_argument("--log", metavar="OUT.csv", default=None, help="write every command, state and link change")
    parser.add_argument("--trace", metavar="OUT.json|OUT.csv", default=None, help="write the ink strokes, board metres")
    parser.add_argument("--png", metavar="OUT.png", default=None, help="write a picture of the board's ink")
    parser.add_argument("--viewer", action="store_true", help="show MuJoCo's passive viewer (needs a display)")
    parser.add_argument("--quiet", action="store_true", help="print only the summary, not every command")
    parser.set_defaults(func=run)


def _suffix(option: str, path, allowed: tuple[str, ...]) -> None:
    from pathlib import Path

    from humar_jax.errors import ConfigError

    if path is not None and Path(path).suffix.lower() not in allowed:
        raise ConfigError(f"{option} {path}: give a file name ending in {' or '.join(allowed)}")


def configs(args: argparse.Namespace):
    """``(decoder config, CommandMap, ServerConfig)`` from the options; :class:`ConfigError` on bad ones."""
    from humar_jax.errors import ConfigError
    from humar_jax.robot import commands as C
    from humar_jax.robot import decoders as D
    from humar_jax.robot.server import DEFAULT_IGNORE_FLAGS, ServerConfig, used_groups
    from humar_jax.validate import check_range, check_rate_hz

    if not 0 <= args.udp_port < 65536:
        raise ConfigError(f"--udp-port must be 0-65535 (0: any free port), got {args.udp_port}")
    rate = check_rate_hz("--frame-rate", args.frame_rate, 0.5, 1000.0)
    if args.duration is not None:
        check_range("--duration", args.duration, 0.1, 7 * 24 * 3600.0, unit=" s")
    hold = check_range("--hold-s", args.hold_s, 0.05, 3600.0, unit=" s")
    pause = check_range("--pause-s", args.pause_s, hold, 3600.0, unit=" s", hint="--pause-s must be >= --hold-s")
    if args.decoder == "vote":
        check_range("--vote-s", args.vote_s, 0.1, 60.0, unit=" s")
        check_range("--vote-threshold", args.vote_threshold, 0.0, 0.99)
        decoder = D.VoteConfig(threshold=args.vote_threshold, buffer_s=args.vote_s, frame_rate_hz=rate)
    elif args.decoder == "hmm":
        check_range("--hmm-threshold", args.hmm_threshold, 0.5, 0.999999)
        check_range("--hmm-switch-rate", args.hmm_switch_rate, 1e-4, 0.5 * rate, unit=" /s",
                    hint="at most half a switch per frame")
        check_range("--hmm-temperature", args.hmm_temperature, 0.01, 100.0)
        check_range("--hmm-floor", args.hmm_floor, 1e-9, 0.099)
        check_range("--cusum-refractory", args.cusum_refractory, 0.0, 60.0, unit=" s")
        decoder = D.HmmConfig(threshold=args.hmm_threshold, switch_rate_per_s=args.hmm_switch_rate,
                              temperature=args.hmm_temperature, prob_floor=args.hmm_floor,
                              refractory_s=args.cusum_refractory, frame_rate_hz=rate)
    else:
        check_range("--cusum-threshold", args.cusum_threshold, 0.1, 1000.0, unit=" nats")
        check_range("--cusum-clip", args.cusum_clip, 0.01, 100.0, unit=" nats")
        check_range("--cusum-drift", args.cusum_drift, 0.0, 100.0, unit=" nats")
        check_range("--cusum-refractory", args.cusum_refractory, 0.0, 60.0, unit=" s")
        decoder = D.CusumConfig(threshold_nats=args.cusum_threshold, evidence_clip_nats=args.cusum_clip,
                                drift_nats=args.cusum_drift, refractory_s=args.cusum_refractory, frame_rate_hz=rate)
    if args.ignore_flags is None:
        flags = DEFAULT_IGNORE_FLAGS
    elif args.ignore_flags.strip().lower() == "none":
        flags = ()
    else:
        flags = tuple(f.strip() for f in args.ignore_flags.split(",") if f.strip())
    cmap = C.load_command_map(args.commands) if args.commands else C.default_command_map()
    used_groups(cmap)
    if args.viewer:
        import os

        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ConfigError("--viewer needs a display (DISPLAY is not set); run without it (headless)")
    return decoder, cmap, ServerConfig(hold_s=hold, pause_s=pause, ignore_flags=flags)


def run(args: argparse.Namespace) -> int:
    import sys

    from humar_jax import interrupts
    from humar_jax.errors import ConfigError
    from humar_jax.io.udp import ActionReceiver
    from humar_jax.robot import server as S
    from humar_jax.safe_io import check_outputs

    decoder, cmap, cfg = configs(args)
    _suffix("--log", args.log, (".csv",))
    _suffix("--trace", args.trace, (".json", ".csv"))
    _suffix("--png", args.png, (".png",))
    check_outputs({"--commands": args.commands}, {"--log": args.log, "--trace": args.trace, "--png": args.png})
    try:
        rx = ActionReceiver(args.host, args.udp_port)
    except OSError as exc:
        raise ConfigError(f"cannot listen on {args.host}:{args.udp_port}: {exc.strerror or exc}") from None
    viewer = None
    if args.viewer:
        import mujoco.viewer

        viewer = mujoco.viewer.launch_passive

    def show(ev):
        if not args.quiet and ev.kind in ("command", "state", "link", "session"):
            print(f"{ev.t_s:8.2f} s  {ev.kind:<7} {ev.value:<9} {ev.detail}", flush=True)

    try:
        server = S.RobotServer(rx, decoder, cmap, cfg, viewer=viewer, on_event=show)
        print(f"listening on {rx.address[0]}:{rx.address[1]} ({args.decoder} decoder, groups "
              f"{', '.join(server.tables)}; {'viewer' if viewer else 'headless'}; Ctrl-C to stop)", flush=True)
        summary = server.run(args.duration)
    finally:
        rx.close()
    S.write_outputs(server, args.log, args.trace, args.png)
    interrupts.done()
    print(S.format_summary(summary), flush=True)
    for option, path in (("--log", args.log), ("--trace", args.trace), ("--png", args.png)):
        if path:
            print(f"  wrote {option} {path}", file=sys.stderr)
    return 0
