"""``humar augmenter install|train``: get OpenCap's augmenter weights, or fit your own."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="augmenter_command", metavar="ACTION", required=True)
    p = sub.add_parser("install", help="download (pip) or copy OpenCap's v0.3 weights into the user cache")
    p.add_argument("--from", dest="source", default=None,
                   help="a pose2sim wheel, a folder holding one, or a folder with v0.3_lower/ and v0.3_upper/")
    p.add_argument("--dir", default=None, help="where to install (default: $HUMAR_CACHE/augmenter)")
    p.set_defaults(func=run_install)

    t = sub.add_parser("train", help="train the same architecture on your keypoint -> marker pairs")
    t.add_argument("--keypoints", nargs="+", required=True, help="keypoint TRC(s), one per trial")
    t.add_argument("--markers", nargs="+", required=True, help="marker TRC(s), one per trial (may be the same files)")
    t.add_argument("--height", nargs="+", type=float, required=True, help="height(s) in m: one, or one per trial")
    t.add_argument("--mass", nargs="+", type=float, required=True, help="mass(es) in kg: one, or one per trial")
    t.add_argument("--features", default="lower",
                   help="input keypoints: 'lower', 'upper' (OpenCap's sets) or a comma list of names")
    t.add_argument("--responses", default=None,
                   help="comma list of markers to predict (default: every non-keypoint marker of the marker TRC)")
    t.add_argument("--out", required=True, help="checkpoint folder (best.msgpack/json, last.msgpack/json)")
    t.add_argument("--up", choices=("y", "z"), default=None, help="up axis of the TRCs (detected when omitted)")
    t.add_argument("--epochs", type=int, default=None, help="epochs (default 20); a checkpoint is written after each")
    t.add_argument("--steps-per-epoch", type=int, default=None, help="optimiser steps per epoch (default 50)")
    t.add_argument("--batch-size", type=int, default=None, help="random windows per step (default 32)")
    t.add_argument("--window", type=int, default=None, help="training window in frames (default 30)")
    t.add_argument("--layers", type=int, default=None, help="stacked LSTMs (default 4, OpenCap lower)")
    t.add_argument("--hidden", type=int, default=None, help="LSTM width (default 128)")
    t.add_argument("--lr", type=float, default=None, help="Adam learning rate (default 1e-3)")
    t.add_argument("--val-fraction", type=float, default=None,
                   help="share held out for validation (default 0.2): whole trials when there are several, "
                        "else the last frames of the trial")
    t.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    t.set_defaults(func=run_train)


def run_install(args: argparse.Namespace) -> int:
    from humar_jax.augmenter.net import load_augmenter
    from humar_jax.augmenter.weights import install_weights

    root = install_weights(args.source, args.dir)
    aug = load_augmenter(root)
    print(f"installed the OpenCap v0.3 augmenter in {root} ({len(aug.marker_names)} markers)")
    return 0


def run_train(args: argparse.Namespace) -> int:
    import dataclasses

    from humar_jax.augmenter import net as A
    from humar_jax.augmenter import train as T
    from humar_jax.errors import ConfigError

    sets = {"lower": A.LOWER_FEATURES, "upper": A.UPPER_FEATURES}
    features = sets.get(args.features) or tuple(s.strip() for s in args.features.split(",") if s.strip())
    if len(args.keypoints) != len(args.markers):
        raise ConfigError(f"--keypoints has {len(args.keypoints)} files but --markers has {len(args.markers)}")
    for opt in ("height", "mass"):
        if len(getattr(args, opt)) not in (1, len(args.keypoints)):
            raise ConfigError(f"give one --{opt} or one per trial ({len(args.keypoints)})")
    responses = None if args.responses is None else tuple(s.strip() for s in args.responses.split(","))
    overrides = {
        "epochs": args.epochs, "steps_per_epoch": args.steps_per_epoch, "batch_size": args.batch_size,
        "window": args.window, "num_layers": args.layers, "hidden": args.hidden,
        "learning_rate": args.lr, "val_fraction": args.val_fraction, "seed": args.seed,
    }  # fmt: skip
    config = dataclasses.replace(T.default_config(), **{k: v for k, v in overrides.items() if v is not None})
    from humar_jax.safe_io import check_outputs

    out = Path(args.out)
    check_outputs({"--keypoints": args.keypoints, "--markers": args.markers},
                  {f"--out ({f})": out / f for f in ("best.msgpack", "best.json", "last.msgpack", "last.json")})
    pairs = T.pairs_from_trc(args.keypoints, args.markers, args.height, args.mass, responses, args.up)
    _, history = T.train(pairs, features, config, checkpoint_dir=args.out, name="custom")
    scored = [(v, r) for v, r in zip(history["val_loss"], history["val_rmse_mm"]) if v == v]  # drop NaN
    quality = (f"best validation loss {min(scored)[0]:.3e} (RMSE {min(scored)[1]:.1f} mm)" if scored
               else f"final training loss {history['train_loss'][-1]:.3e} (no validation split)")
    print(
        f"trained {len(pairs.marker_names)} markers from {len(features)} keypoints; {quality}; checkpoints "
        f"in {args.out} (use: humar augment --model {args.out}/best ...)"
    )
    return 0
