"""``humar body``: body-model utilities.

``humar body plot --out model.png [--height 1.72] [--mass 70] [--q "knee_flexion_r=40,..."]
[--view iso|front|side|back|top] [--static STATIC.trc [--frames 0:10] [--up y|z]] [--labels]``

Renders the model (skeleton, the 43 ``_study`` markers, the 26 HALPE26 keypoints, segment frames)
in a pose given in degrees (root coordinates ``pelvis_tilt/list/rotation`` in degrees,
``pelvis_tx/ty/tz`` in metres). With ``--static`` the model is calibrated on that TRC window and
drawn in the window's own pose (from ``angles_from_markers``), with the measured markers overlaid.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humar_jax.errors import HumarError, InputFileError
from humar_jax.skeletons import gather_named


def register(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="body_command", metavar="ACTION")
    p = sub.add_parser("plot", help="render the model in a pose to a PNG", description="render the model to a PNG")
    p.add_argument("--out", required=True, help="output PNG path")
    p.add_argument("--height", type=float, default=1.72, help="stature in metres (default 1.72)")
    p.add_argument("--mass", type=float, default=70.0, help="body mass in kg (default 70)")
    p.add_argument("--q", default="", help='pose overrides, degrees: "knee_flexion_r=40,shoulder_flexion_l=90"')
    p.add_argument("--view", default="iso", help="iso, front, side, back or top (default iso)")
    p.add_argument("--static", default=None, help="calibrate on this marker TRC and draw its pose")
    p.add_argument("--frames", default="0:10", help="static window START:STOP (frames, default 0:10)")
    p.add_argument("--up", choices=("y", "z"), default=None,
                   help="the --static TRC's up axis (default: detected from the marker names; a contradicting "
                        "--up is refused)")
    p.add_argument("--labels", action="store_true", help="print marker names")
    p.set_defaults(func=run_plot)
    parser.set_defaults(func=lambda args: (parser.print_help(), 0)[1])


#: ``--q`` bounds of the root: translations (m) and rotations (deg).
ROOT_RANGE_M, ROOT_RANGE_DEG = (-10.0, 10.0), (-180.0, 180.0)


def parse_pose(text: str) -> dict[str, float]:
    """``"knee_flexion_r=40, pelvis_ty=0.9"`` -> ``{"knee_flexion_r": 40.0, "pelvis_ty": 0.9}``.

    Joint values must lie within the physiological limits of :mod:`humar_jax.body.limits`, root
    rotations within +-180 deg and root translations within +-10 m."""
    from humar_jax.body.dofs import DOF_NAMES, ROOT_NAMES
    from humar_jax.body.limits import default_limits_deg, limit_source
    from humar_jax.validate import check_range

    out: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise HumarError(f"--q item {item!r} is not NAME=VALUE")
        name, val = (s.strip() for s in item.split("=", 1))
        if name not in DOF_NAMES and name not in ROOT_NAMES:
            raise HumarError(f"--q: unknown coordinate {name!r}; choose from {', '.join(ROOT_NAMES + DOF_NAMES)}")
        try:
            value = float(val)
        except ValueError:
            raise HumarError(f"--q: {name}={val!r} is not a number") from None
        if name in DOF_NAMES:
            lo, hi = default_limits_deg()[DOF_NAMES.index(name)]
            hint = f"degrees, within the joint's range of motion ({limit_source(name).split(' (')[0]})"
        else:
            (lo, hi), unit = ((ROOT_RANGE_M, "metres") if ROOT_NAMES.index(name) < 3 else (ROOT_RANGE_DEG, "degrees"))
            hint = unit
        out[name] = check_range(f"--q {name}", value, lo, hi, hint)
    return out


def _frames(text: str, n: int) -> slice:
    from humar_jax.validate import parse_frame_range

    return slice(*parse_frame_range(text, n, option="--frames"))


def run_plot(args) -> int:
    import jax.numpy as jnp
    import numpy as np

    from humar_jax.body import topology as topo
    from humar_jax.body.dofs import DOF_NAMES, ROOT_NAMES
    from humar_jax.body.fk import forward_kinematics_jit, standing_root
    from humar_jax.body.segment_frames import angles_from_markers
    from humar_jax.body.model import default_model
    from humar_jax.body.plot import VIEWS, plot_fk

    from humar_jax.safe_io import check_outputs, staged
    from humar_jax.validate import check_subject

    if args.view not in VIEWS:
        raise HumarError(f"--view {args.view!r}: choose one of {', '.join(VIEWS)}")
    check_subject(args.height, args.mass)
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if Path(args.out).suffix.lower().lstrip(".") not in formats:
        raise HumarError(f"--out {args.out}: the image format is told by the extension; use one of "
                         f"{', '.join('.' + f for f in sorted(formats))}")
    pose = parse_pose(args.q)
    if args.up and not args.static:
        raise HumarError("--up is the up axis of the --static TRC; give --static too")
    check_outputs({"--static": args.static}, {"--out": args.out})
    observed = None
    if args.static:
        from humar_jax.body.calibration import calibrate_static
        from humar_jax.io.trc import read_trc_world

        trc, p_world, _ = read_trc_world(args.static, up=args.up, verify_up=True)
        window = p_world[_frames(args.frames, trc.num_frames)]
        model = calibrate_static(window, trc.names, args.height, args.mass)
        missing = [n for n in topo.MARKER_NAMES if n not in trc.names]
        if missing:
            raise InputFileError(f"{args.static} lacks _study markers needed to draw its pose: {', '.join(missing)}")
        observed = np.nanmean(gather_named(window, trc.names, topo.MARKER_NAMES), axis=0)
        root, q = (np.asarray(a, dtype=np.float64) for a in angles_from_markers(jnp.asarray(observed), model))
        what = f"calibrated on {Path(args.static).name}, frames {args.frames}"
    else:
        model = default_model(args.height, args.mass)
        root = np.asarray(standing_root(model), dtype=np.float64)
        q = np.zeros(22)
        what = f"anthropometric model, {args.height:.2f} m"
    for name, v in pose.items():
        if name in DOF_NAMES:
            q[DOF_NAMES.index(name)] = np.deg2rad(v)
        else:
            i = ROOT_NAMES.index(name)
            root[i] = v if i < 3 else np.deg2rad(v)
    res = forward_kinematics_jit(model, jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32))
    title = what + (f"\n{args.q}" if args.q else "")
    with staged(args.out) as (tmp,):
        plot_fk(res, tmp, view=args.view, title=title, observed_markers_m=observed, show_labels=args.labels)
    print(f"wrote {args.out}")
    return 0
