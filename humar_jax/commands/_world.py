"""The world-frame options shared by every command that loads a calibration (argparse only, no JAX).

See :mod:`humar_jax.camera.world` and ``docs/cameras.md`` ("World frame").
"""

from __future__ import annotations

import argparse


def add_world_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group(
        "world frame (the project's world is Z up, metres, floor at z = 0; a calibration whose world "
        "is not is converted or refused)")
    g.add_argument("--calib-up", metavar="AXIS", default=None,
                   help="up axis of the calibration's world as stored: +z, -z, +y, -y, +x, -x (write "
                        "--calib-up=-y: a value starting with '-' needs the '='); default: what the format "
                        "says (Pose2Sim/Qualisys/OpenCV per-camera +z, Panoptic -y; a stereo YAML is refused)")
    g.add_argument("--world-from-camera", type=int, metavar="N", default=None,
                   help="build a Z-up world on the floor under camera N (1-based, calibration order): "
                        "origin on the floor below its lens, +y its view direction; needs --floor")
    g.add_argument("--floor", type=float, metavar="H", default=None,
                   help="with --world-from-camera: height of that camera's lens above the floor, metres")
    g.add_argument("--pitch-deg", type=float, metavar="P", default=None,
                   help="with --world-from-camera: that camera looks P degrees below the horizon "
                        "(default 0: level; its image rows are assumed horizontal)")


def world_options(args: argparse.Namespace):
    """The :class:`~humar_jax.camera.world.WorldOptions` of parsed arguments."""
    from humar_jax.camera.world import WorldOptions

    return WorldOptions(up=args.calib_up, from_camera=args.world_from_camera, floor_m=args.floor,
                        pitch_deg=args.pitch_deg)
