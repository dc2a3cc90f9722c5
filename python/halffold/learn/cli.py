"""The ``halffold train`` and ``halffold rank`` subcommands (registered by :mod:`halffold.cli`; torch, h5py and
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
        to_end=args.to_end,
        init=args.init,
        resume=args.resume,
        rank_every=args.rank_every,
        val_samples=args.val_samples,
        rank_steps=args.rank_steps,
        group_loss=args.group_loss,
        group_batch=args.group_batch,
        cloth_loss=args.cloth_loss,
        model={
            **({"graph_refresh": args.graph_refresh} if args.graph_refresh is not None else {}),
            **({"z_motion": True} if args.z_motion else {}),
            **({"cloth_reader": True} if args.cloth_reader else {}),
            **({"cloth_gain": args.cloth_gain} if args.cloth_gain is not None else {}),
            **({"cloth_film": True} if args.cloth_film else {}),
        },
    )
    record = train(cfg)
    best = record.get("best", {})
    print(
        f"best epoch {best.get('epoch')}: validation loss {best.get('val_loss', float('nan')):.4e} "
        f"({record['stopped']}, {record['minutes']:.1f} min) -> {args.out}/model.safetensors"
    )
    return 0


def _rank(args: argparse.Namespace) -> int:
    import torch

    from halffold.exceptions import ConfigError, UsageError
    from halffold.learn import ranking
    from halffold.learn.agents import load_model
    from halffold.learn.entries import members

    if args.merge:
        given = [f"--{name}" for name in _RUN_ONLY if getattr(args, name) not in (None, [], False)]
        if given:
            raise UsageError(f"--merge joins the results of runs; {', '.join(given)} set a run: give one or the other")
        merged = ranking.merge([_rank_result(f) for f in args.merge])  # carries its runs' model, candidates, config
        return _report(merged, args.title or str(merged["model"] or "shipped small"), args.out, {})
    torch.set_num_threads(args.threads)
    if args.floor and not args.rescore:
        raise UsageError("--floor scores recorded steps: give them with --rescore FILE")
    if args.simulator and args.rescore:
        raise ConfigError("--simulator rolls out from the true state of each step: it needs a run, not --rescore")
    settings = _planner_settings(args.config)
    if settings and args.rescore:
        raise ConfigError("--config sets the planner of a run; --rescore scores recorded candidates: give one")
    model = None if args.floor else [load_model(m) for m in members(args.model)]  # one model or an ensemble
    title = args.title or ("the cloth left unchanged (no model)" if args.floor else args.model or "shipped small")
    if args.rescore:
        result = ranking.rescore(model, args.rescore)
    else:
        folds = ranking.select_folds(args.folds)
        simulators = {spec: ranking.parse_simulator(spec) for spec in args.simulator}
        result = ranking.ranking(
            model,
            folds,
            candidates=args.candidates,
            progress=True,
            save_to=args.record,
            simulators=simulators,
            threads=args.threads,
            **settings,
        )
    return _report(result, title, args.out, {"model": args.model, "candidates": args.candidates, "config": settings})


def _report(result: dict[str, Any], title: str, out: str | None, head: dict[str, Any]) -> int:
    """Prints ``halffold rank``'s table and writes ``head`` and ``result`` to ``out`` as JSON."""
    import json
    from pathlib import Path

    from halffold.learn import ranking

    print(ranking.markdown(result, title))
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(json.dumps({**head, **result}, indent=1))
    return 0


#: ``halffold rank``'s options that set up a run (or a rescore): ``--merge`` takes none of them.
_RUN_ONLY = ("model", "config", "folds", "record", "rescore", "floor", "simulator")


def _rank_result(path: str) -> dict[str, Any]:
    """A ``halffold rank --out`` file, or an error naming it."""
    import json
    from pathlib import Path

    from halffold.exceptions import ConfigError

    try:
        result = json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ConfigError(f"{path}: not JSON ({err})", field="merge") from None
    if not isinstance(result, dict) or not {"folds", "steps"} <= set(result):
        raise ConfigError(f"{path}: not a result of halffold rank --out (no folds and steps)", field="merge")
    return result


def _planner_settings(text: str | None) -> dict[str, Any]:
    """``--config``'s JSON object: AdaFold's MPPI settings for the ranked run."""
    from halffold.agents import MPPI_SETTINGS
    from halffold.exceptions import ConfigError, json_object
    from halffold.learn.agents import ADAFOLD_KEYWORDS

    if not text:
        return {}
    settings = json_object("--config", text, "planner settings", '{"covariance": 0.111}')
    own_option = {"model", "candidates", "threads"}
    clash = sorted(own_option & settings.keys())
    if clash:
        raise ConfigError(f"--config: give {', '.join(clash)} with its own option (--{clash[0]})")
    allowed = {*MPPI_SETTINGS, *ADAFOLD_KEYWORDS} - own_option
    unknown = sorted(settings.keys() - allowed)
    if unknown:
        known = ", ".join(sorted(allowed))
        raise ConfigError(f"--config: unknown planner settings {unknown}; AdaFold's settings: {known}")
    return settings


def _probe(args: argparse.Namespace) -> int:
    import json

    import torch

    from halffold.exceptions import UsageError
    from halffold.learn import probe
    from halffold.learn.agents import load_model

    for flag, value in (("--horizon", args.horizon), ("--trajectories", args.trajectories)):
        if value < 1:
            raise UsageError(f"{flag} must be at least 1, got {value}")
    torch.set_num_threads(args.threads)
    result = probe.report(
        load_model(args.model), trajectories=args.trajectories, horizon=args.horizon, progress=not args.quiet
    )
    print(json.dumps(result, indent=1))
    return 0


def add_commands(sub: Any) -> None:
    """Adds ``train`` and ``rank`` to the ``halffold`` command's subparsers."""
    t = sub.add_parser(
        "train",
        help="train AdaFold's model (forward model and adaptation module) on a dataset",
        description="Multi-step MSE over M autoregressive steps (every step's loss summed), K frames of "
        "history, augmentation, Adam; validation on a separate seed range with early stopping. Writes "
        "OUT/model.safetensors, OUT/model.json and TensorBoard logs in OUT/tb.",
    )
    t.add_argument(
        "--data",
        nargs="+",
        default=["data/adafold.h5"],
        help="dataset(s) of halffold collect, joined (default: %(default)s)",
    )
    t.add_argument(
        "--val-data",
        nargs="+",
        default=None,
        help="validation dataset(s) (other seeds), joined; default: the --val-fraction of --data with the highest seeds",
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
    t.add_argument(
        "--no-adaptation",
        action="store_true",
        help="no adaptation module g_ψ (z absent; with --cloth-reader, z is the cloth read alone)",
    )
    t.add_argument("--no-augment", action="store_true", help="no augmentation")
    t.add_argument("--seed", type=int, default=0, help="(default: %(default)s)")
    t.add_argument("--device", default="cpu", help="cpu or cuda (default: %(default)s)")
    t.add_argument(
        "--threads",
        type=int,
        default=None,
        help="CPU threads; on a CPU each batch is split into this many shards run at once (default: min(2, cores))",
    )
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument(
        "--to-end",
        action="store_true",
        help="every window runs to its trajectory's end (place reaching included), as the planner uses the model; "
        "--horizon is then the longest rollout trained on (e.g. 18)",
    )
    t.add_argument(
        "--graph-refresh",
        type=int,
        default=None,
        metavar="R",
        help="recompute the neighbour graph from the predicted cloud every R steps of a rollout (0: never)",
    )
    t.add_argument(
        "--z-motion",
        action="store_true",
        help="g_ψ also sees each point's motion since the previous frame (tracked points: the particle "
        "observations; with --init, added with zero weights)",
    )
    t.add_argument(
        "--cloth-reader",
        action="store_true",
        help="z also holds the cloth read linearly from the episode's first frame, fitted in closed form on the "
        "training data's first frames (random cloths: `collect --randomize`; particle observations only; with "
        "--init, f_θ's two new inputs start at zero weights)",
    )
    t.add_argument(
        "--cloth-gain",
        type=float,
        default=None,
        metavar="G",
        help="with --cloth-reader, its numbers multiplied by G before f_θ: with Adam, a learning rate G times "
        "higher on f_θ's cloth inputs alone (default: 1)",
    )
    t.add_argument(
        "--cloth-film",
        action="store_true",
        help="with --cloth-reader, the cloth also scales and shifts f_θ's per-point features before its head "
        "(FiLM; with --init, added with zero weights)",
    )
    t.add_argument("--val-samples", type=int, default=None, help="validate on at most this many windows")
    t.add_argument("--init", default=None, metavar="CKPT", help="start from this checkpoint's weights and config")
    t.add_argument("--resume", action="store_true", help="continue the run in --out from its last epoch")
    t.add_argument("--rank-steps", default=None, metavar="FILE", help="recorded steps of `halffold rank --record`")
    t.add_argument(
        "--group-loss",
        type=float,
        default=0.0,
        metavar="W",
        help="weight of the loss on what sets apart the windows of a group: a trajectory of `collect --branches` "
        "and its branches (the candidates of one planning step), or one episode's moves on other cloths (`collect "
        "--cloth-groups`); default: 0, none",
    )
    t.add_argument(
        "--cloth-loss",
        type=float,
        default=0.0,
        metavar="W",
        help="weight of a loss that reads the cloth's (elastic, bending) from z through a linear head, so that z "
        "must carry the cloth (random cloths in the data: `collect --randomize`); default: 0, none",
    )
    t.add_argument(
        "--group-batch", type=int, default=2, help="with --group-loss, whole groups added to each batch (default: 2)"
    )
    t.add_argument(
        "--rank-every", type=int, default=0, metavar="E", help="the cheap ranking metric every E epochs (0: never)"
    )
    t.set_defaults(run=_train)

    r = sub.add_parser(
        "rank",
        help="the ranking benchmark: does a model rank MPPI's candidates as the simulator does",
        description="Runs AdaFold with MODEL on the frozen held-out folds of halffold.learn.ranking and, at each "
        "control step, scores the planner's candidates with the model and with the simulator (from the true "
        "state): Spearman, top-10%% hit rate, regret, end-state RMSE and IoU bias, at t = 0 and t > 0.",
    )
    r.add_argument(
        "--model", default=None, help="checkpoint, or several joined by + (an ensemble; default: the shipped small)"
    )
    r.add_argument("--candidates", type=int, default=100, help="N (default: %(default)s)")
    r.add_argument(
        "--config",
        default=None,
        metavar="JSON",
        help="the planner's other settings as JSON, e.g. '{\"covariance\": 0.111}' (default: AdaFold's own)",
    )
    r.add_argument(
        "--folds",
        default=None,
        help="N: only the first N of the six frozen folds; extra: six more (other seeds and cloths); all: the twelve",
    )
    r.add_argument("--threads", type=int, default=1, help="torch threads (default: %(default)s)")
    r.add_argument("--out", default=None, help="write the result as JSON here")
    r.add_argument("--record", default=None, metavar="FILE", help="also save the steps (.npz) for --rank-steps")
    r.add_argument("--rescore", default=None, metavar="FILE", help="score MODEL on these recorded steps instead")
    r.add_argument(
        "--floor",
        action="store_true",
        help="with --rescore: score the steps with the cloth left where it is (the cost's model-free part alone)",
    )
    r.add_argument(
        "--simulator",
        action="append",
        default=[],
        metavar="SPEC",
        help="also score the candidates with a misspecified simulator, the model's ceiling: another cloth's stiffness "
        "(cloth=training, elastic=E, bending=B in N/m), noise on each start position (noise=STD, metres) or one "
        "offset of the whole cloth (shift=STD per axis, metres); repeatable",
    )
    r.add_argument(
        "--merge",
        nargs="+",
        default=None,
        metavar="JSON",
        help="instead of a run: join the --out files of runs of one model and settings on disjoint folds",
    )
    r.add_argument("--title", default=None, help="the table's first header cell (default: the model's path)")
    r.set_defaults(run=_rank)

    z = sub.add_parser(
        "probe",
        help="what z holds: the identical-action z swap across and within cloths, and a linear probe of the cloth",
        description="Collects held-out data (5 cloths with identical action histories; random cloths) and reports "
        "the model's error with its own z, another cloth's and another window's, with 95% intervals over episodes "
        "(halffold.learn.probe), and the "
        "R^2 of a ridge regression from z to (elastic, bending) on held-out cloths, and how much of what sets the "
        "cloths' motions apart the model predicts (cloth_effect).",
    )
    z.add_argument("--model", default=None, help="checkpoint (default: the shipped small)")
    z.add_argument("--trajectories", type=int, default=16, help="per cloth for the swap (default: %(default)s)")
    z.add_argument(
        "--horizon",
        type=int,
        default=3,
        help="steps of each window the swap and the cloth's effect score (default: %(default)s, as training)",
    )
    z.add_argument("--threads", type=int, default=1, help="torch threads (default: %(default)s)")
    z.add_argument("--quiet", action="store_true", help="no progress bar")
    z.set_defaults(run=_probe)
