"""The ``halffold collect`` and ``halffold train`` subcommands (registered by
:mod:`halffold.cli`; torch, h5py and safetensors are imported only when they run)."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

__all__ = ["add_commands"]


def _collect(args: argparse.Namespace) -> int:
    if args.threads is not None:
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    if args.ray is not None:
        from halffold.bench import distributed

        if not distributed.check_installed("halffold collect"):
            return 2
    from halffold.learn.dataset import collect

    cloth: dict[str, Any] = {}
    for key in ("elastic", "bending", "width", "height", "resolution", "mass"):
        value = getattr(args, key)
        if value is not None:
            cloth[key] = value
    config: dict[str, Any] = json.loads(args.config) if args.config else {}
    if args.rotation is not None:
        config.setdefault("randomize", {})["rotation"] = args.rotation
    if args.jitter is not None:
        config["jitter"] = {"translation": args.jitter[0], "rotation": args.jitter[1]}
    summary = collect(
        args.out,
        args.trajectories,
        steps=args.steps,
        seed=args.seed,
        num_envs=args.envs,
        cloth=cloth,
        randomize=args.randomize,
        config=config,
        preset=args.preset,
        camera=args.camera,
        progress=not args.quiet,
        ray=args.ray,
        chunk=args.chunk,
    )
    print(
        f"{summary['trajectories']} trajectories, {summary['transitions']} transitions in "
        f"{summary['seconds']:.1f} s -> {summary['path']} (mean final IoU {summary['mean_final_iou']:.3f})"
    )
    return 0


def _train(args: argparse.Namespace) -> int:
    from halffold.learn.train import Augment, TrainConfig, train

    aug = Augment()
    if args.no_augment:
        aug = Augment(rotation=0.0, translation=0.0, scale=0.0, noise=0.0)
    cfg = TrainConfig(
        data=args.data,
        out=args.out,
        size=args.size,
        val_data=args.val_data,
        val_fraction=args.val_fraction,
        epochs=args.epochs,
        batch=args.batch,
        lr=args.lr,
        horizon=args.horizon,
        history=args.history,
        patience=args.patience,
        max_minutes=args.max_minutes,
        samples_per_epoch=args.samples_per_epoch,
        labels=not args.no_labels,
        adaptation=not args.no_adaptation,
        seed=args.seed,
        device=args.device,
        threads=args.threads,
        progress=not args.quiet,
        augment=aug,
    )
    record = train(cfg)
    best = record.get("best", {})
    print(
        f"best epoch {best.get('epoch')}: validation loss {best.get('val_loss', float('nan')):.4e} "
        f"({record['stopped']}, {record['minutes']:.1f} min) -> {args.out}/model.safetensors"
    )
    return 0


def add_commands(sub: Any) -> None:
    """Adds ``collect`` and ``train`` to the ``halffold`` command's subparsers."""
    from halffold.bench import distributed

    c = sub.add_parser(
        "collect",
        help="collect AdaFold's dataset (constrained random trajectories) into an HDF5 file",
        description="Runs the paper's constrained random sampler (T random moves, then straight to the place) "
        "on the native vector env and writes every frame to an HDF5 file (schema: docs/DATA.md). "
        "Trajectory i is reset with seed SEED + i: the same seed writes the same file.",
    )
    c.add_argument("--out", default="data/adafold.h5", help="the HDF5 file (default: %(default)s)")
    c.add_argument("--trajectories", type=int, default=1000, help="number of trajectories (default: %(default)s)")
    c.add_argument("--steps", type=int, default=12, help="random moves per trajectory, T (default: %(default)s)")
    c.add_argument("--seed", type=int, default=0, help="first reset seed (default: %(default)s)")
    c.add_argument("--envs", type=int, default=8, help="envs of the native batch (default: %(default)s)")
    c.add_argument("--threads", type=int, default=None, help="RAYON_NUM_THREADS of the batch (default: all cores)")
    distributed.add_argument(
        c,
        "spread the trajectories over Ray tasks (one CPU and a batch of --envs each), on the cluster at ADDRESS "
        "or without it on a local Ray instance; the same file as without Ray",
    )
    c.add_argument("--chunk", type=int, default=50, help="trajectories per Ray task (default: %(default)s)")
    c.add_argument(
        "--elastic", type=float, default=None, help="cloth elastic stiffness, N/m (default: the preset's 40)"
    )
    c.add_argument(
        "--bending", type=float, default=None, help="cloth bending stiffness, N/m (default: the preset's 60)"
    )
    c.add_argument("--width", type=float, default=None, help="cloth width, m")
    c.add_argument("--height", type=float, default=None, help="cloth height, m")
    c.add_argument("--resolution", type=int, default=None, help="particles along x")
    c.add_argument("--mass", type=float, default=None, help="cloth mass, kg")
    c.add_argument("--randomize", action="store_true", help="random cloths: elastic and bending in [20, 100] per reset")
    c.add_argument(
        "--rotation", type=float, default=None, help="random initial rotation within +-DEG (with --randomize)"
    )
    c.add_argument(
        "--jitter",
        type=float,
        nargs=2,
        metavar=("METRES", "DEG"),
        default=None,
        help="initial pose jitter: translation (m) and rotation (deg)",
    )
    c.add_argument("--config", default=None, help="any other env config, as JSON")
    c.add_argument("--preset", default="default", choices=["default", "reference"], help="config preset")
    c.add_argument("--camera", action="store_true", help="also store the labelled camera clouds")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(run=_collect)

    t = sub.add_parser(
        "train",
        help="train AdaFold's model (forward model and adaptation module) on a dataset",
        description="Multi-step MSE over M autoregressive steps (every step's loss summed), K frames of "
        "history, augmentation, Adam; validation on a separate seed range with early stopping. Writes "
        "OUT/model.safetensors, OUT/model.json and TensorBoard logs in OUT/tb.",
    )
    t.add_argument("--data", default="data/adafold.h5", help="dataset of halffold collect (default: %(default)s)")
    t.add_argument(
        "--val-data",
        default=None,
        help="validation dataset (other seeds); default: the --val-fraction of --data with the highest seeds",
    )
    t.add_argument("--val-fraction", type=float, default=0.1, help="(default: %(default)s)")
    t.add_argument("--out", default="runs/small", help="output folder (default: %(default)s)")
    t.add_argument("--size", default="small", choices=["small", "paper"], help="model size (default: %(default)s)")
    t.add_argument("--epochs", type=int, default=400, help="(default: %(default)s)")
    t.add_argument("--batch", type=int, default=32, help="(default: %(default)s)")
    t.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default: %(default)s)")
    t.add_argument("--horizon", type=int, default=3, help="M, predicted steps per sample (default: %(default)s)")
    t.add_argument("--history", type=int, default=3, help="K, past frames for z (default: %(default)s)")
    t.add_argument(
        "--patience",
        type=int,
        default=10,
        help="early stopping: epochs without a better validation loss (default: %(default)s)",
    )
    t.add_argument("--max-minutes", type=float, default=None, help="stop after this much training time")
    t.add_argument("--samples-per-epoch", type=int, default=None, help="cap an epoch at this many samples")
    t.add_argument("--no-labels", action="store_true", help="whole cloud in and out (the AdaFold-NL model)")
    t.add_argument("--no-adaptation", action="store_true", help="no adaptation module (z absent)")
    t.add_argument("--no-augment", action="store_true", help="no augmentation")
    t.add_argument("--seed", type=int, default=0, help="(default: %(default)s)")
    t.add_argument("--device", default="cpu", help="cpu or cuda (default: %(default)s)")
    t.add_argument("--threads", type=int, default=None, help="torch threads (default: min(2, cores))")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(run=_train)
