"""``humar calibrate``: checkerboard intrinsics, solvePnP extrinsics, calibration file conversion.

    humar calibrate intrinsics --images DIR [DIR ...] --corners 4 7 --square-mm 60 --out calib.toml
    humar calibrate extrinsics --calib calib.toml --board-images IMG [IMG ...] --corners 4 7 --square-mm 60 --out new.toml
    humar calibrate extrinsics --calib calib.toml --points cam01.csv [cam02.csv ...] --out new.toml
    humar calibrate convert Calib.qca.txt calib.toml        (any readable format -> Pose2Sim TOML)
    humar calibrate show calib.toml

One image folder (or image) / correspondence file per camera, in calibration order. Every command
writes a Pose2Sim TOML (atomically) and prints a per-camera table.
"""

from __future__ import annotations

import argparse
import sys

from humar_jax.commands._world import add_world_arguments, world_options


def register(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="calib_action", metavar="ACTION")
    parser.set_defaults(func=lambda args: (parser.print_help(), 0)[1])

    def board_args(p, required: bool):
        p.add_argument("--corners", type=int, nargs=2, metavar=("COLS", "ROWS"), required=required,
                       help="inner corners per row and per column, as OpenCV's patternSize and Pose2Sim's "
                            "corners_nb (a board of 5x8 squares has 4 7)")
        p.add_argument("--square-mm", type=float, required=required, help="side of a square, millimetres")
        p.add_argument("--detect-max-px", type=int, default=0,
                       help="detect corners on a copy downscaled to this longest side, refine at full "
                            "resolution (0: full resolution; default)")

    p = sub.add_parser("intrinsics", help="intrinsics from checkerboard images, one folder per camera",
                       description="Intrinsics (K, k1 k2 p1 p2 [k3]) from checkerboard images with OpenCV "
                                   "(findChessboardCorners, cornerSubPix, calibrateCamera).")
    p.add_argument("--images", nargs="+", required=True, metavar="DIR",
                   help="one folder of board images per camera (or one image file per camera)")
    board_args(p, required=True)
    p.add_argument("--out", required=True, help="Pose2Sim TOML to write")
    p.add_argument("--names", nargs="+", help="camera names (default cam_01, cam_02, ... or --update's)")
    p.add_argument("--update", metavar="CALIB",
                   help="existing calibration whose extrinsics (and other cameras) are kept; the cameras "
                        "named by --names (default: the first N) get the new intrinsics")
    p.add_argument("--units", choices=("m", "cm", "mm"), help="length unit of --update's file")
    p.add_argument("--fit-k3", action="store_true", help="also fit k3 (default: k3 = 0; needs many images)")
    p.add_argument("--fix-principal-point", action="store_true", help="keep the principal point at the centre")
    p.add_argument("--fix-aspect-ratio", action="store_true", help="force fx = fy")
    p.add_argument("--min-images", type=int, default=3, help="fewest images with a board (default 3)")
    p.set_defaults(func=run_intrinsics)

    p = sub.add_parser("extrinsics", help="camera poses by solvePnP from a board image or 3D-2D points",
                       description="World->camera poses by cv2.solvePnP, keeping the intrinsics of --calib.")
    p.add_argument("--calib", required=True, help="calibration with the intrinsics (any readable format)")
    p.add_argument("--units", choices=("m", "cm", "mm"), help="length unit of --calib's file")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--board-images", nargs="+", metavar="IMG",
                     help="one image per camera of one board pose: the board defines the world (origin at "
                          "a corner, z towards the cameras)")
    src.add_argument("--points", nargs="+", metavar="CSV",
                     help="one CSV per camera with columns x_m,y_m,z_m,u_px,v_px (world metres, pixels)")
    board_args(p, required=False)
    p.add_argument("--cameras", nargs="+", help="names of the cameras the images/files belong to "
                                                "(default: all cameras of --calib, in order)")
    p.add_argument("--out", required=True, help="Pose2Sim TOML to write (not --calib: an input is never overwritten)")
    p.set_defaults(func=run_extrinsics)

    p = sub.add_parser("convert", help="convert a calibration (qca, yml, json, toml) to Pose2Sim TOML or OpenCV YAML")
    p.add_argument("src", help="input calibration")
    p.add_argument("dst", help="output: .toml (Pose2Sim) or .yml/.yaml/.xml (OpenCV)")
    p.add_argument("--units", choices=("m", "cm", "mm"), help="length unit of the input")
    p.add_argument("--cameras", nargs="+", help="cameras to keep, in this order")
    add_world_arguments(p)
    p.set_defaults(func=run_convert)

    p = sub.add_parser("show", help="print a calibration's cameras (intrinsics, positions) and its world frame")
    p.add_argument("src")
    p.add_argument("--units", choices=("m", "cm", "mm"), help="length unit of the input")
    add_world_arguments(p)
    p.set_defaults(func=run_show)


def _board(args):
    from humar_jax.camera.checkerboard import Board
    from humar_jax.errors import ConfigError
    from humar_jax.validate import check_count, check_range

    if args.corners is None or args.square_mm is None:
        raise ConfigError("--board-images needs --corners COLS ROWS and --square-mm")
    cols, rows = (check_count(f"--corners {what}", v, 2, 100, "inner corners of the board")
                  for what, v in zip(("COLS", "ROWS"), args.corners))
    square_mm = check_range("--square-mm", args.square_mm, 1.0, 1000.0, "the side of one square in millimetres")
    check_count("--detect-max-px", args.detect_max_px, 0, 100_000)
    return Board(corners_cols_rows=(cols, rows), square_m=square_mm / 1000.0)


def _print_table(rig, rms=None, file=None) -> None:
    import numpy as np

    file = file or sys.stdout  # looked up per call: sys.stdout may have been replaced since import

    C = np.asarray(rig.camera_centres_world_m(), np.float64)
    print(f"{'camera':>10} {'w x h':>11} {'fx':>9} {'fy':>9} {'cx':>8} {'cy':>8} {'k1':>8} {'k2':>8} "
          f"{'p1':>8} {'p2':>8} {'centre_world_m':>24}" + (f" {'rms_px':>7}" if rms else ""), file=file)
    for i, n in enumerate(rig.names):
        K, d = np.asarray(rig.K[i], np.float64), np.asarray(rig.dist[i], np.float64)
        w, h = rig.size_wh[i] if rig.size_wh else (0, 0)
        line = (f"{n:>10} {f'{w}x{h}':>11} {K[0, 0]:9.2f} {K[1, 1]:9.2f} {K[0, 2]:8.2f} {K[1, 2]:8.2f} "
                f"{d[0]:8.4f} {d[1]:8.4f} {d[2]:8.5f} {d[3]:8.5f} "
                f"{'(' + ', '.join(f'{x:6.3f}' for x in C[i]) + ')':>24}")
        if rms:
            line += f" {rms.get(n, float('nan')):7.3f}"
        print(line, file=file)


def run_intrinsics(args) -> int:
    import numpy as np

    from humar_jax.camera.io import read_calibration_file, write_calibration_toml
    from humar_jax.camera.model import make_rig
    from humar_jax.camera.checkerboard import IntrinsicsConfig, calibrate_intrinsics, list_images
    from humar_jax.errors import ConfigError
    from humar_jax.safe_io import check_outputs
    from humar_jax.validate import check_count

    board = _board(args)
    check_count("--min-images", args.min_images, 1, 10_000)
    check_outputs({"--images": args.images, "--update": args.update}, {"--out": args.out})
    cfg = IntrinsicsConfig(fix_k3=not args.fit_k3, fix_principal_point=args.fix_principal_point,
                           fix_aspect_ratio=args.fix_aspect_ratio, detect_max_px=args.detect_max_px,
                           min_images=args.min_images, progress=sys.stderr.isatty())
    # the extrinsics of --update are kept as they are, in its world (recorded in the metadata)
    base, base_world = read_calibration_file(args.update, units=args.units) if args.update else (None, None)
    if args.names and len(args.names) != len(args.images):
        raise ConfigError(f"{len(args.images)} image folders but {len(args.names)} --names")
    names = list(args.names or (base.names[: len(args.images)] if base else
                                [f"cam_{i + 1:02d}" for i in range(len(args.images))]))
    if base is not None:
        unknown = [n for n in names if n not in base.names]
        if unknown or len(args.images) > base.num_views:
            raise ConfigError(f"--update {args.update} has cameras {', '.join(base.names)}; "
                              f"cannot place {', '.join(unknown) or f'{len(args.images)} folders'}")
    folders = [list_images(d) for d in args.images]  # fail early on a missing folder
    results = {}
    for name, folder, files in zip(names, args.images, folders):
        print(f"{name}: {len(files)} images in {folder}", file=sys.stderr)
        res = calibrate_intrinsics(files, board, cfg, label=name)
        for r in res.rejected:
            print(f"  board not found, skipped: {r}", file=sys.stderr)
        worst = int(np.argmax(res.per_image_rms_px))
        print(f"  {len(res.used)} images used, RMS reprojection {res.rms_px:.3f} px "
              f"(worst {res.per_image_rms_px[worst]:.3f} px: {res.used[worst]})", file=sys.stderr)
        results[name] = res
    if base is None:
        rig = make_rig([r.K for r in results.values()], [r.dist for r in results.values()],
                       np.tile(np.eye(3), (len(names), 1, 1)), np.zeros((len(names), 3)), names,
                       [r.size_wh for r in results.values()])
    else:
        K, D = np.array(base.K, np.float64), np.array(base.dist, np.float64)
        sizes = list(base.size_wh)
        for n, r in results.items():
            i = base.names.index(n)
            K[i], D[i], sizes[i] = r.K, r.dist, r.size_wh
        rig = make_rig(K, D, base.R_cam_world, base.t_cam_world_m, base.names, sizes)
    rms = {n: r.rms_px for n, r in results.items()}
    write_calibration_toml(args.out, rig, metadata={"intrinsics_rms_px": float(np.mean(list(rms.values()))),
                                                    **(base_world.metadata() if base_world else {})})
    _print_table(rig, rms)
    if base is None:
        print(f"wrote {args.out} (extrinsics not calibrated yet: run `humar calibrate extrinsics`)")
    else:
        print(f"wrote {args.out} (extrinsics kept from {args.update})")
    return 0


def run_extrinsics(args) -> int:
    from pathlib import Path

    import numpy as np

    from humar_jax.camera.io import read_calibration_file, write_calibration_toml
    from humar_jax.camera.model import make_rig
    from humar_jax.camera.checkerboard import extrinsics_from_board_image, read_correspondences, solve_extrinsics
    from humar_jax.errors import ConfigError
    from humar_jax.safe_io import check_outputs

    sources = args.board_images or args.points
    check_outputs({"--calib": args.calib, "--board-images/--points": sources}, {"--out": args.out})
    base, _ = read_calibration_file(args.calib, units=args.units)  # its intrinsics; the new poses define the world
    out = args.out
    names = list(args.cameras or base.names)
    unknown = [n for n in names if n not in base.names]
    if unknown:
        raise ConfigError(f"unknown cameras {', '.join(unknown)}; {args.calib} has {', '.join(base.names)}")
    if len(sources) != len(names):
        raise ConfigError(f"{len(sources)} {'images' if args.board_images else 'point files'} for "
                          f"{len(names)} cameras ({', '.join(names)}); give one per camera or --cameras")
    R, T = np.array(base.R_cam_world, np.float64), np.array(base.t_cam_world_m, np.float64)
    rms = {}
    for name, src in zip(names, sources):
        i = base.names.index(name)
        K, d = np.asarray(base.K[i], np.float64), np.asarray(base.dist[i], np.float64)
        if args.board_images:
            R[i], T[i], rms[name] = extrinsics_from_board_image(Path(src), _board(args), K, d, args.detect_max_px)
        else:
            p, uv = read_correspondences(src)
            R[i], T[i], rms[name] = solve_extrinsics(p, uv, K, d)
    rig = make_rig(base.K, base.dist, R, T, base.names, base.size_wh)
    write_calibration_toml(out, rig, metadata={"extrinsics_rms_px": float(np.mean(list(rms.values())))})
    _print_table(rig, rms)
    print(f"wrote {out}")
    return 0


def run_convert(args) -> int:
    from humar_jax.camera.io import read_calibration_world, write_calibration_opencv, write_calibration_toml

    from humar_jax.errors import ConfigError
    from humar_jax.safe_io import check_outputs

    check_outputs({"SRC": args.src}, {"DST": args.dst})
    dst = str(args.dst).lower()
    if not dst.endswith((".toml", ".yml", ".yaml", ".xml")):
        raise ConfigError(f"{args.dst}: the output must end with .toml (Pose2Sim) or .yml/.yaml/.xml (OpenCV)")
    # written in the project's world (converted or refused like every reader), which the metadata records
    rig, frame = read_calibration_world(args.src, units=args.units, cameras=args.cameras, world=world_options(args))
    write = write_calibration_toml if dst.endswith(".toml") else write_calibration_opencv
    write(args.dst, rig, metadata=frame.metadata())
    _print_table(rig)
    print(frame.describe())
    print(f"wrote {args.dst}")
    return 0


def run_show(args) -> int:
    """The cameras in the project's world; a file whose world would be refused is shown in its own frame."""
    from humar_jax.camera.io import read_calibration_file
    from humar_jax.camera.world import to_project_world
    from humar_jax.errors import CalibrationError

    rig, file_world = read_calibration_file(args.src, units=args.units)
    try:
        rig, frame = to_project_world(rig, file_world, world_options(args), source=str(args.src))
        _print_table(rig)
        print(frame.describe())
    except CalibrationError as exc:
        _print_table(rig)
        print(f"world: the file's own frame (origin: {file_world.origin}), NOT the project's: {exc}")
    return 0
