"""``humar train``: train the action recogniser (one model per label group) on a HUMAR-S or skeleton dataset."""

from __future__ import annotations

import argparse

VARIANTS = ("sar", "act", "act-loss", "act-mask")
#: humar_jax.recognition.data.INPUT_KINDS (kept here so `humar --help` imports no JAX)
INPUT_KINDS = ("angles", "angles-true", "pose", "jcp", "markers")


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, metavar="DIR", help="a HUMAR-S dataset (humar synth) or a skeleton dataset (humar dataset import)")
    parser.add_argument("--out", required=True, metavar="CKPT", help="checkpoint file to write (.msgpack)")
    parser.add_argument("--model", choices=VARIANTS, default="sar",
                        help="sar: AcT-mu-SAR (per-step labels, causal mask, CE + T-MSE; default); act: AcT-mu "
                             "(class token, one label per window); act-loss: per-step + T-MSE, no mask; act-mask: "
                             "per-step CE with the causal mask (the paper's Table III rows)")
    parser.add_argument("--input", choices=INPUT_KINDS, default="angles",
                        help="joint angles the project derived (default), ground-truth angles (the ceiling), the "
                             "derived angles posed on a standard body, triangulated keypoints (a skeleton dataset: its "
                             "joints) or augmented markers (world metres)")
    parser.add_argument("--split", choices=("sequence", "subject"), default=None,
                        help="sequence (HUMAR-S default): per subject the last trial tests, the two before validate "
                             "(the paper's); subject: the last two subjects test, the one before validates (a "
                             "skeleton dataset: its manifest's subject split, the default)")
    parser.add_argument("--window", type=int, default=20, help="frames per window (default 20 = 2 s at 10 Hz)")
    parser.add_argument("--epochs", type=int, default=60, help="most epochs per group (default 60)")
    parser.add_argument("--batch", type=int, default=256, help="windows per step (default 256)")
    parser.add_argument("--lr", type=float, default=1e-4, help="Adam's initial learning rate, cosine-decayed (1e-4)")
    parser.add_argument("--patience", type=int, default=10,
                        help="stop a group after this many epochs without a better validation accuracy (0: never)")
    parser.add_argument("--stride", type=int, default=1, help="train on every N-th window (default 1: all)")
    parser.add_argument("--class-weights", action="store_true", help="weight classes by inverse frequency")
    parser.add_argument("--time-scale", type=float, default=0.0, metavar="X",
                        help="augmentation: read each training window at a random speed in [1/(1+X), 1+X] (default "
                             "0: off; 0.25 helps small real datasets)")
    parser.add_argument("--noise", type=float, default=0.0, metavar="SD",
                        help="augmentation: Gaussian noise of SD training standard deviations on the inputs (default 0)")
    parser.add_argument("--seed", type=int, default=0, help="seed of initialisation, batch order and dropout")
    parser.add_argument("--devices", default="1", metavar="all|N",
                        help="data-parallel training: each batch split over N devices (or all of jax.devices()), "
                             "parameters replicated; --batch must be a multiple of N (default 1: one device). The "
                             "same loss curve as one device to float rounding (docs/devices.md)")
    parser.add_argument("--distributed", action="store_true",
                        help="multi-host: call jax.distributed.initialize first (then --devices all spans every "
                             "host); start the same command on every host")
    parser.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                        help="with --distributed: process 0's address (default $JAX_COORDINATOR_ADDRESS; none of the "
                             "three set: JAX detects SLURM / Open MPI / Kubernetes)")
    parser.add_argument("--num-processes", type=int, default=None, metavar="N",
                        help="with --distributed: number of processes (default $JAX_NUM_PROCESSES)")
    parser.add_argument("--process-id", type=int, default=None, metavar="I",
                        help="with --distributed: this process's id, 0..N-1 (default $JAX_PROCESS_ID)")
    parser.add_argument("--resume", action="store_true", help="continue the training saved in --out")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from humar_jax import interrupts
    from humar_jax.errors import ConfigError
    from humar_jax.safe_io import check_outputs
    from humar_jax.validate import check_count

    check_count("--window", args.window, 1, 10_000)
    check_count("--seed", args.seed, 0, 2**31 - 1)
    from humar_jax import devices as DV

    if not args.distributed and (args.coordinator or args.num_processes is not None or args.process_id is not None):
        raise ConfigError("--coordinator, --num-processes and --process-id go with --distributed")
    if args.distributed:  # before anything asks JAX for its devices
        DV.initialize_distributed(args.coordinator, args.num_processes, args.process_id)
    n_dev = DV.device_count(args.devices)
    if args.batch % n_dev:
        raise ConfigError(f"--batch {args.batch} does not split over {n_dev} devices (--devices {args.devices}): use "
                          f"a multiple of {n_dev}")
    from humar_jax.recognition.train import TrainConfig

    tcfg = TrainConfig(epochs=args.epochs, batch_size=args.batch, learning_rate=float(args.lr), seed=args.seed,
                       patience=args.patience, class_weights=args.class_weights, stride=args.stride,
                       time_scale=float(args.time_scale), noise=float(args.noise)).validate()
    if not Path(args.data, "manifest.json").is_file():
        raise ConfigError(f"--data {args.data}: no manifest.json there (a HUMAR-S folder from `humar synth` or a "
                          "skeleton dataset from `humar dataset import`)")
    from humar_jax.pipeline.recognition_data import is_skeleton_dataset, open_dataset

    split = args.split or ("subject" if is_skeleton_dataset(open_dataset(args.data)) else "sequence")
    if args.resume and not Path(args.out).is_file():
        raise ConfigError(f"--resume: {args.out} does not exist yet; run without --resume first")
    check_outputs({"--data": args.data}, {"--out": args.out}, input_folders={"--data": args.data})
    from humar_jax.pipeline.recognize import train_checkpoint

    with DV.default_devices(n_dev):  # train_group's devices (not a TrainConfig field: checkpoints resume on any)
        summary = train_checkpoint(args.data, args.out, variant=args.model, input_kind=args.input, split=split,
                                   window=args.window, config=tcfg, resume=args.resume, progress=not args.no_progress)
    interrupts.done()
    for name, s in summary["groups"].items():
        print(f"group {name}: {s['classes']} classes, {s['params']} parameters, best epoch {s['best_epoch'] + 1} of "
              f"{s['epochs']}, validation accuracy {s['val_acc']:.3f}, {s['seconds']:.0f} s")
    print(f"wrote {args.out}")
    return 0
