"""The ``halffold rl train`` and ``halffold rl eval`` subcommands (registered by
:mod:`halffold.cli`; Stable-Baselines3 and torch are imported only when they run)."""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["add_commands"]


def _train(args: argparse.Namespace) -> int:
    from halffold.rl.train import TrainConfig, train

    cfg = TrainConfig(algo=args.algo, steps=args.steps, envs=args.envs, obs=args.obs, env=json.loads(args.env), seed=args.seed, out=args.out,
                      device=args.device, overrides=list(args.hp), eval_every=args.eval_every,
                      eval_episodes=args.eval_episodes, eval_seed=args.eval_seed,
                      checkpoint_every=args.checkpoint_every, threads=args.threads or None, verbose=args.verbose)
    s = train(cfg)
    print(f"{s['algo'].upper()} ({s['obs']}, {s['envs']} envs): {s['env_steps']} env steps in {s['wall_s']:.1f} s "
          f"({s['env_steps_per_s']:.0f} env steps/s with updates and evaluations, "
          f"{s['train_env_steps_per_s']:.0f} without evaluations)")
    print(f"final IoU {s['final_iou']:.3f} +- {s['final_iou_std']:.3f} on {cfg.eval_episodes} eval episodes (fixed seeds) "
          f"(best {s['best_final_iou']:.3f}) -> {args.out}/{{policy.safetensors,summary.json,curve.png}}, "
          f"TensorBoard: {args.out}/tb")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from halffold.rl.evaluate import evaluate

    r = evaluate(args.checkpoint, episodes=args.episodes, seed=args.seed, device=args.device,
                 deterministic=not args.stochastic)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(f"{r['agent']}: mean final IoU {r['mean_final_iou']:.3f} +- {r['std_final_iou']:.3f}, success rate "
              f"{r['success_rate']:.2f} over {r['episodes']} episodes (seeds {r['seeds'][0]}..{r['seeds'][1]}, "
              f"{r['seconds']:.1f} s)")
    return 0


def add_commands(sub: Any) -> None:
    """Adds ``rl`` (with ``train`` and ``eval``) to the ``halffold`` command's subparsers."""
    from halffold.rl.hyperparams import ALGOS, POLICIES

    rl = sub.add_parser("rl", help="online RL with Stable-Baselines3 (SAC, TD3, PPO, DDPG): train and evaluate",
                        description="Trains Stable-Baselines3 agents on the native vector env with the shipped "
                        "hyperparameters (halffold/rl/hyperparams/ALGO.json) and scores them like any other agent.")
    rl_sub = rl.add_subparsers(dest="rl_command", metavar="COMMAND", required=True)

    t = rl_sub.add_parser("train", help="train an SB3 agent; writes a checkpoint, TensorBoard logs, a curve",
                          description="Trains on halffold.sb3.make_vec_env, evaluates on fixed seeds every "
                          "--eval-every env steps (mean final IoU), writes safetensors checkpoints, TensorBoard "
                          "logs (OUT/tb), the learning curve OUT/curve.png and OUT/summary.json.")
    t.add_argument("--algo", choices=ALGOS, default="sac", help="algorithm (default: %(default)s)")
    t.add_argument("--steps", type=int, default=None, help="env steps, all envs together (default: the file's)")
    t.add_argument("--envs", type=int, default=None, help="envs of the native batch (default: the file's)")
    t.add_argument("--obs", choices=list(POLICIES), default="particles",
                   help="observations: particles (MultiInputPolicy) or particles_flat (MlpPolicy)")
    t.add_argument("--env", default="{}", metavar="JSON",
                   help="other env kwargs as JSON, e.g. '{\"randomize\": true}' (default: the default cloth)")
    t.add_argument("--seed", type=int, default=0, help="seed of the model and the training envs (default: 0)")
    t.add_argument("--out", default="runs/rl", help="output folder (default: %(default)s)")
    t.add_argument("--device", default="cpu", help="torch device: cpu, cuda, auto (default: %(default)s)")
    t.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE",
                   help="override a hyperparameter (VALUE as JSON; policy_kwargs.KEY for policy kwargs); repeatable")
    t.add_argument("--eval-every", type=int, default=5000, help="env steps between evaluations (default: 5000)")
    t.add_argument("--eval-episodes", type=int, default=16, help="episodes per evaluation (default: 16)")
    t.add_argument("--eval-seed", type=int, default=1_000_000,
                   help="evaluation episode i is reset with EVAL_SEED + i (default: %(default)s)")
    t.add_argument("--checkpoint-every", type=int, default=None,
                   help="env steps between checkpoints (default: --eval-every)")
    t.add_argument("--threads", type=int, default=1,
                   help="torch threads; 0: torch's default (default: 1, which keeps torch off the env's cores)")
    t.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (default: 0)")
    t.set_defaults(run=_train)

    e = rl_sub.add_parser("eval", help="score a trained policy with halffold.agents.rollout",
                          description="Loads a checkpoint folder of `halffold rl train` and runs it on "
                          "HalfFold-v0 like any other agent; episode i is reset with SEED + i.")
    e.add_argument("--checkpoint", required=True, help="folder with policy.safetensors and policy.json")
    e.add_argument("--episodes", type=int, default=10, help="episodes (default: %(default)s)")
    e.add_argument("--seed", type=int, default=0, help="first reset seed (default: %(default)s)")
    e.add_argument("--device", default="cpu", help="torch device (default: %(default)s)")
    e.add_argument("--stochastic", action="store_true", help="sample actions instead of the deterministic ones")
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.set_defaults(run=_eval)
