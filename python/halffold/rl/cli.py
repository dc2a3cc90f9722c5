"""The ``halffold rl train`` and ``halffold rl eval`` subcommands (registered by
:mod:`halffold.cli`; Stable-Baselines3 and torch are imported only when they run)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from halffold.exceptions import UsageError, json_object

__all__ = ["add_commands", "UsageError"]

_ENV_EXAMPLE = '{"randomize": true}'


def _creating(out: str) -> None:
    """Says that ``--out`` is created when it does not exist yet."""
    import sys

    if not Path(out).exists():
        print(f"{out} does not exist: creating it (and its missing parents)", file=sys.stderr)


def _check_hyperparams(args: argparse.Namespace) -> None:
    """``--hp`` against the algorithm's hyperparameters, as ``train`` checks them, before anything is written."""
    from halffold.rl import hyperparams

    try:
        hp = hyperparams.apply_overrides(hyperparams.load(args.algo), list(args.hp))
        bad = hyperparams.invalid_keys(args.algo, hp, args.obs)
        if bad:
            raise ValueError(f"not {args.algo.upper()} hyperparameters: {', '.join(bad)}")
        hyperparams.sb3_kwargs(hp)
    except (ValueError, KeyError) as err:
        raise UsageError(f"--hp {' '.join(args.hp)}: {err}") from err


def _train(args: argparse.Namespace) -> int:
    from halffold.rl.train import TrainConfig, train

    cfg = TrainConfig(
        algo=args.algo,
        steps=args.steps,
        envs=args.envs,
        obs=args.obs,
        env=json_object("--env", args.env, "env kwargs", _ENV_EXAMPLE),
        seed=args.seed,
        out=args.out,
        device=args.device,
        overrides=list(args.hp),
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        eval_seed=args.eval_seed,
        checkpoint_every=args.checkpoint_every,
        threads=args.threads or None,
        verbose=args.verbose,
    )
    _check_hyperparams(args)
    _creating(args.out)
    s = train(cfg)
    print(
        f"{s['algo'].upper()} ({s['obs']}, {s['envs']} envs): {s['env_steps']} env steps in {s['wall_s']:.1f} s "
        f"({s['env_steps_per_s']:.0f} env steps/s with updates and evaluations, "
        f"{s['train_env_steps_per_s']:.0f} without evaluations)"
    )
    print(
        f"final IoU {s['final_iou']:.3f} +- {s['final_iou_std']:.3f} on {cfg.eval_episodes} eval episodes (fixed seeds) "
        f"(best {s['best_final_iou']:.3f}) -> {args.out}/{{policy.safetensors,summary.json,curve.png}}, "
        f"TensorBoard: {args.out}/tb"
    )
    return 0


def _eval(args: argparse.Namespace) -> int:
    from halffold.rl.evaluate import evaluate

    r = evaluate(
        args.checkpoint, episodes=args.episodes, seed=args.seed, device=args.device, deterministic=not args.stochastic
    )
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(
            f"{r['agent']}: mean final IoU {r['mean_final_iou']:.3f} +- {r['std_final_iou']:.3f}, success rate "
            f"{r['success_rate']:.2f} over {r['episodes']} episodes (seeds {r['seeds'][0]}..{r['seeds'][1]}, "
            f"{r['seconds']:.1f} s)"
        )
    return 0


def _offline(args: argparse.Namespace) -> int:
    import time

    import torch

    from halffold.rl import critic_agent, offline

    torch.set_num_threads(args.threads)
    config = {
        "env_kwargs": json_object("--env", args.env, "env kwargs", _ENV_EXAMPLE),
        "seed": args.seed,
        "critic_hidden": args.critic_hidden,
        "learning_rate": args.lr,
        "batch_size": args.batch,
        "gamma": args.gamma,
        "policy_kwargs": {"net_arch": [64, 64]},
    }
    start = time.perf_counter()
    model = offline.make_model(buffer_size=args.buffer, **config)
    n = offline.fill_replay_buffer(model, args.data, args.max_trajectories)
    out = Path(args.out)
    _creating(args.out)

    def save(steps: int, losses: list[float]) -> None:
        critic_agent.save(model, out, config)
        record = {
            "data": args.data,
            "transitions": n,
            "gradient_steps": steps,
            "critic_loss": losses,
            "seconds": time.perf_counter() - start,
        }
        (out / "train.json").write_text(json.dumps(record, indent=2) + "\n")

    saved = [0]  # the steps of the last checkpoint

    def checkpoint(steps: int, losses: list[float]) -> None:
        if args.save_every and steps - saved[0] >= args.save_every:
            save(steps, losses)
            saved[0] = steps

    losses = offline.train_offline(
        model, args.gradient_steps, args.batch, chunk=args.log_every, progress=not args.quiet, on_chunk=checkpoint
    )
    save(args.gradient_steps, losses)
    seconds = time.perf_counter() - start
    print(
        f"{n} transitions, {args.gradient_steps} gradient steps in {seconds:.1f} s: critic loss "
        f"{losses[0]:.3e} -> {losses[-1]:.3e} -> {out}/critic.safetensors"
    )
    return 0


def add_commands(sub: Any) -> None:
    """Adds ``rl`` (with ``train`` and ``eval``) to the ``halffold`` command's subparsers."""
    from halffold.rl.hyperparams import ALGOS, POLICIES

    rl = sub.add_parser(
        "rl",
        help="online RL with Stable-Baselines3 (SAC, TD3, PPO, DDPG): train and evaluate",
        description="Trains Stable-Baselines3 agents on the native vector env with the shipped "
        "hyperparameters (halffold/rl/hyperparams/ALGO.json) and scores them like any other agent.",
    )
    rl_sub = rl.add_subparsers(dest="rl_command", metavar="COMMAND", required=True)

    t = rl_sub.add_parser(
        "train",
        help="train an SB3 agent; writes a checkpoint, TensorBoard logs, a curve",
        description="Trains on halffold.sb3.make_vec_env, evaluates on fixed seeds every "
        "--eval-every env steps (mean final IoU), writes safetensors checkpoints, TensorBoard "
        "logs (OUT/tb), the learning curve OUT/curve.png and OUT/summary.json.",
    )
    t.add_argument("--algo", choices=ALGOS, default="sac", help="algorithm (default: %(default)s)")
    t.add_argument("--steps", type=int, default=None, help="env steps, all envs together (default: the file's)")
    t.add_argument("--envs", type=int, default=None, help="envs of the native batch (default: the file's)")
    t.add_argument(
        "--obs",
        choices=list(POLICIES),
        default="particles",
        help="observations: particles (MultiInputPolicy) or particles_flat (MlpPolicy)",
    )
    t.add_argument(
        "--env",
        default="{}",
        metavar="JSON",
        help="other env kwargs as JSON, e.g. '{\"randomize\": true}' (default: the default cloth)",
    )
    t.add_argument("--seed", type=int, default=0, help="seed of the model and the training envs (default: 0)")
    t.add_argument("--out", default="runs/rl", help="output folder (default: %(default)s)")
    t.add_argument("--device", default="cpu", help="torch device: cpu, cuda, auto (default: %(default)s)")
    t.add_argument(
        "--hp",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a hyperparameter (VALUE as JSON; policy_kwargs.KEY for policy kwargs); repeatable",
    )
    t.add_argument("--eval-every", type=int, default=5000, help="env steps between evaluations (default: 5000)")
    t.add_argument("--eval-episodes", type=int, default=16, help="episodes per evaluation (default: 16)")
    t.add_argument(
        "--eval-seed",
        type=int,
        default=1_000_000,
        help="evaluation episode i is reset with EVAL_SEED + i (default: %(default)s)",
    )
    t.add_argument(
        "--checkpoint-every", type=int, default=None, help="env steps between checkpoints (default: --eval-every)"
    )
    t.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads; 0: torch's default (default: 1, which keeps torch off the env's cores)",
    )
    t.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (default: 0)")
    t.set_defaults(run=_train)

    e = rl_sub.add_parser(
        "eval",
        help="score a trained policy with halffold.agents.rollout",
        description="Loads a checkpoint folder of `halffold rl train` and runs it on "
        "HalfFold-v0 like any other agent; episode i is reset with SEED + i.",
    )
    e.add_argument("--checkpoint", required=True, help="folder with policy.safetensors and policy.json")
    e.add_argument("--episodes", type=int, default=10, help="episodes (default: %(default)s)")
    e.add_argument("--seed", type=int, default=0, help="first reset seed (default: %(default)s)")
    e.add_argument("--device", default="cpu", help="torch device (default: %(default)s)")
    e.add_argument("--stochastic", action="store_true", help="sample actions instead of the deterministic ones")
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.set_defaults(run=_eval)

    o = rl_sub.add_parser(
        "offline",
        help="DDPG-Critic: SB3 DDPG with a per-point critic, offline on a collect dataset",
        description="Fills SB3 DDPG's replay buffer from an HDF5 file of `halffold collect` "
        "(env reward: the change of fold IoU) and trains it with model.train, no env interaction. "
        "Writes OUT/critic.{safetensors,json} and OUT/train.json; run it with the bench agent "
        "ddpg-critic,checkpoint=OUT.",
    )
    o.add_argument("--data", default="data/adafold.h5", help="the dataset (default: %(default)s)")
    o.add_argument("--out", default="runs/ddpg-critic", help="output folder (default: %(default)s)")
    o.add_argument("--env", default="{}", metavar="JSON", help="env kwargs of the dataset's cloth (its geometry)")
    o.add_argument("--buffer", type=int, default=20_000, help="replay buffer size (default: %(default)s)")
    o.add_argument("--max-trajectories", type=int, default=None, help="use only the first N trajectories")
    o.add_argument("--gradient-steps", type=int, default=1000, help="gradient steps (default: %(default)s)")
    o.add_argument("--batch", type=int, default=64, help="batch size (default: %(default)s)")
    o.add_argument("--lr", type=float, default=1e-3, help="learning rate (default: %(default)s)")
    o.add_argument("--gamma", type=float, default=0.99, help="discount (default: %(default)s)")
    o.add_argument("--critic-hidden", type=int, default=64, help="width of the per-point critic (default: 64)")
    o.add_argument("--log-every", type=int, default=50, help="gradient steps per logged critic loss (default: 50)")
    o.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    o.add_argument("--threads", type=int, default=1, help="torch threads (default: %(default)s)")
    o.add_argument(
        "--save-every", type=int, default=1000, help="write the checkpoint every N gradient steps (0: only at the end)"
    )
    o.add_argument("--quiet", action="store_true", help="no progress bar")
    o.set_defaults(run=_offline)
