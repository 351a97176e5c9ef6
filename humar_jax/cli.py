"""The ``humar`` command: a thin dispatcher over :mod:`humar_jax.commands`.

Each sub-command lives in its own module under ``humar_jax/commands/`` exposing
``register(subparsers)``; it parses its arguments and calls library functions. Keeping one module
per sub-command (rather than one growing ``cli.py``) keeps every file small and lets the heavy
imports (JAX, OpenCV, onnxruntime) happen only for the command that needs them.

User errors (:class:`humar_jax.errors.HumarError`) are printed as ``error: ...`` without a traceback
and exit with status 2.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import os
import signal
import sys

from humar_jax import __version__
from humar_jax.errors import HumarError

# (sub-command, module under humar_jax.commands, one-line help). Order is the order of `humar --help`.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("demo", "demo", "run the whole pipeline that exists on an embedded default and plot it"),
    ("calibrate", "calibrate", "checkerboard intrinsics (+ solvePnP extrinsics) -> Pose2Sim TOML"),
    ("triangulate", "triangulate", "OpenPose-style JSON per camera + calibration -> 3D TRC"),
    ("body", "body", "body model utilities (plot)"),
    ("ik", "ik", "inverse kinematics: marker TRC -> joint angles (.mot)"),
    ("augment", "augment", "LSTM marker augmentation: keypoint TRC -> keypoints + _study markers TRC"),
    ("augmenter", "augmenter", "install or train the LSTM marker augmenter"),
    ("synth", "synth", "generate the HUMAR-S synthetic continuous-action dataset"),
    ("dataset", "dataset", "labelled skeleton datasets: import (MSR Action3D, Kinect text, CSV), derive, concat"),
    ("train", "train", "train the action recogniser (AcT-mu-SAR and the paper's variants) on a dataset"),
    ("eval", "evaluate", "evaluate a recogniser checkpoint online on a dataset -> results JSON"),
    ("pose", "pose", "2D pose models: install MediaPipe's BlazePose through pip"),
    ("run", "run", "videos or 2D keypoint JSON + calibration -> 3D keypoints, markers, angles, action labels"),
    ("live", "live", "cameras or videos -> pose -> fused step -> labels over UDP, in real time"),
    ("udp", "udp", "the recogniser's UDP datagrams: listen on a port and print them"),
    ("robot", "robot", "the robot process: UDP labels -> commands -> the simulated KUKA pen, in real time"),
)


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's error format: one ``error:`` line naming the command, exit status 2
    (argparse's own format is a usage block, then ``PROG: error: ...``). Sub-parsers inherit it."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="humar",
        description="humar-jax: real-time, biomechanically consistent human action recognition.",
    )
    parser.add_argument("--version", action="version", version=f"humar-jax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module, help_text in COMMANDS:
        try:
            mod = importlib.import_module(f"humar_jax.commands.{module}")
        except ModuleNotFoundError as exc:  # a sub-command whose module is not written yet
            if exc.name != f"humar_jax.commands.{module}":
                raise
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.register(p)
    return parser


def _enable_compilation_cache() -> None:
    """Persist XLA compilations in the user cache so a second run of a command skips them.

    Set through JAX's environment variables before JAX is imported (``humar --help`` imports no
    JAX); a value already in the environment wins.
    """
    from humar_jax.paths import cache_dir

    # one cache per XLA_FLAGS: an entry compiled under other flags (another host device count) is
    # not told apart by JAX's cache key, and loading it aborted a process here
    flags = os.environ.get("XLA_FLAGS", "").strip()
    sub = "jax" if not flags else "jax-" + hashlib.sha1(flags.encode()).hexdigest()[:10]
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(cache_dir() / sub))
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")
    # a size bound (4 GiB, least recently used evicted) also turns on JAX's file lock around cache
    # reads and writes: two `humar` processes (`humar live` and `humar run`) may share the cache, and
    # an unlocked reader can load a half-written entry and crash (seen: a segmentation fault)
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(4 << 30))


def main(argv: list[str] | None = None) -> int:
    _enable_compilation_cache()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from humar_jax import interrupts

    try:
        with interrupts.handle_sigint():
            result = args.func(args)
    except HumarError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: nothing was written or replaced by the unfinished step", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `humar ... | head`: the reader left; not an error of ours
        return 0
    return int(result or 0)


def console() -> None:
    """Entry point of the ``humar`` console script: :func:`main`, then exit with its status.

    After a closed pipe (``humar ... | head``) stdout is pointed at /dev/null so that the
    interpreter's final flush does not print a second BrokenPipeError. After Ctrl-C the process
    leaves at once (``os._exit``): XLA's threads may still be running the interrupted computation,
    and tearing the interpreter down under them crashed it (SIGSEGV instead of 130) in 5 of 6 tries;
    the temporaries were already removed by the writers' cleanup. Once the command has returned,
    Ctrl-C is ignored: its outputs are complete, so a late Ctrl-C must not report a failure.
    """
    code = main()
    if code != 130:  # the command is over: a Ctrl-C during the flush and teardown must not turn 0 into 130
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    if code == 130:
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    console()
