"""The ``halffold train`` subcommand (registered by :mod:`halffold.cli`; torch, h5py and
safetensors are imported only when it runs)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_commands"]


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
    """Adds ``train`` to the ``halffold`` command's subparsers."""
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
