"""The ``halffold collect`` subcommand (registered by :mod:`halffold.cli`; h5py is imported only
when it runs)."""

from __future__ import annotations

import argparse
import os
from typing import Any

__all__ = ["add_commands"]


def _collect(args: argparse.Namespace) -> int:
    if args.threads is not None:
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    if args.ray is not None:
        from halffold import parallel

        if not parallel.check_installed("halffold collect"):
            return 2
    from halffold.data.collect import collect
    from halffold.exceptions import json_object

    cloth: dict[str, Any] = {}
    for key in ("elastic", "bending", "width", "height", "resolution", "mass"):
        value = getattr(args, key)
        if value is not None:
            cloth[key] = value
    config = (
        json_object("--config", args.config, "env settings", '{"jitter": {"translation": 0.003}}')
        if args.config
        else {}
    )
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
        policy=args.policy,
        noise=args.noise,
        policy_config=json_object("--policy-config", args.policy_config, "the policy's settings", '{"candidates": 30}')
        if args.policy_config
        else None,
        jobs=args.jobs,
        branches=args.branches,
        cloth_groups=args.cloth_groups,
    )
    print(
        f"{summary['trajectories']} trajectories, {summary['transitions']} transitions in "
        f"{summary['seconds']:.1f} s -> {summary['path']} (mean final IoU {summary['mean_final_iou']:.3f})"
    )
    return 0


def _cache(args: argparse.Namespace) -> int:
    from halffold.data.windows import cache_dir, prune_cache

    folder = cache_dir()
    entries = sorted(folder.glob("*.npz")) if folder.is_dir() else []
    size = sum(f.stat().st_size for f in entries)
    if args.clear:
        for f in entries:
            f.unlink()
        print(f"removed {len(entries)} graph files ({size / 2**20:.1f} MiB) from {folder}")
    elif args.older_than is not None or args.max_mib is not None:
        removed, freed = prune_cache(older_than_days=args.older_than, max_mib=args.max_mib)
        print(
            f"removed {removed} graph files ({freed / 2**20:.1f} MiB) from {folder}; "
            f"{len(entries) - removed} kept ({(size - freed) / 2**20:.1f} MiB)"
        )
    else:
        print(
            f"{folder}: {len(entries)} graph files, {size / 2**20:.1f} MiB (rebuilt when needed: --clear removes "
            "them, --older-than DAYS / --max-mib MIB the least recently used)"
        )
    return 0


def _non_negative(name: str) -> Any:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (value >= 0.0 and value != float("inf")):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number >= 0, got {text!r}")
        return value

    return parse


def add_commands(sub: Any) -> None:
    """Adds ``collect`` and ``cache`` to the ``halffold`` command's subparsers."""
    from halffold import parallel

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
    parallel.add_argument(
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
    c.add_argument(
        "--policy",
        default="random",
        help="who acts: random (the paper's constrained sampler, default) or any agent of `halffold bench` "
        "(oracle, tuned-shape, adafold, ...): on-policy data for the model",
    )
    c.add_argument(
        "--noise", type=float, default=0.0, help="exploration noise std added to the policy's actions, [-1, 1] units"
    )
    c.add_argument("--policy-config", default=None, help="the policy's settings as JSON, e.g. '{\"candidates\": 30}'")
    c.add_argument("--jobs", type=int, default=1, help="on-policy trajectories in parallel processes (default: 1)")
    c.add_argument(
        "--branches",
        type=int,
        default=0,
        metavar="B",
        help="with a planning policy (adafold, ...): at every control step also run B of the planner's candidates "
        "on a copy of the true state, each written as a trajectory branching off its parent (default: 0)",
    )
    c.add_argument(
        "--cloth-groups",
        type=int,
        default=0,
        metavar="K",
        help="the random sampler's every episode replayed on K random cloths (the same reset pose and moves; "
        "--trajectories counts them all): windows that differ by the cloth alone, for train --group-loss",
    )
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(run=_collect)

    k = sub.add_parser(
        "cache",
        help="list or clear the cached neighbour graphs of training frames",
        description="halffold train keeps the neighbour graphs of each data file's frames in $HALFFOLD_CACHE "
        "(default ~/.cache/halffold)/graphs, so that the next run on the same file skips building them. "
        "Entries are never removed by training; this lists them, --clear removes them all, and --older-than / "
        "--max-mib remove the least recently used (a run that reads an entry marks it used).",
    )
    what = k.add_mutually_exclusive_group()
    what.add_argument("--clear", action="store_true", help="remove every cached graph file")
    what.add_argument(
        "--older-than",
        type=_non_negative("--older-than"),
        default=None,
        metavar="DAYS",
        help="remove the graph files no run has read for DAYS days",
    )
    k.add_argument(
        "--max-mib",
        type=_non_negative("--max-mib"),
        default=None,
        metavar="MIB",
        help="remove the least recently used graph files until the rest take at most MIB MiB",
    )
    k.set_defaults(run=_cache)
