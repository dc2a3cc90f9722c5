"""``halffold rl train``: Stable-Baselines3 on the native vector env with the shipped
hyperparameters, TensorBoard logs, evaluation on fixed seeds, safetensors checkpoints, a learning
curve and a JSON summary (wall time and env steps per second, updates included)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["TrainConfig", "train", "references"]


@dataclass
class TrainConfig:
    """What ``halffold rl train`` runs."""

    algo: str = "sac"
    #: Env steps (all envs together); None: the file's ``n_timesteps``.
    steps: int | None = None
    #: Envs of the native batch; None: the file's ``n_envs``.
    envs: int | None = None
    obs: str = "particles"
    #: Other kwargs of the env (``cloth``, ``randomize``, ``max_steps``, ``preset``, ``config``).
    env: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    out: str = "runs/rl"
    device: str = "cpu"
    #: ``KEY=VALUE`` overrides of the hyperparameter file.
    overrides: list[str] = field(default_factory=list)
    #: Env steps between evaluations and between checkpoints.
    eval_every: int = 5000
    eval_episodes: int = 16
    #: Evaluation episode i is reset with seed ``eval_seed + i`` (apart from the training seeds).
    eval_seed: int = 1_000_000
    checkpoint_every: int | None = None
    #: torch threads (None: torch's default). One by default: on a small shared CPU torch's
    #: OpenMP threads contend with the env's rayon threads (SAC ran 4.5x faster with 1 than with 2
    #: threads on the 2-core machine).
    threads: int | None = 1
    verbose: int = 0


def references(env_kwargs: dict[str, Any], seed: int, episodes: int) -> dict[str, float]:
    """The final IoUs drawn on the learning curve beside the policy's: Random (seeded like each
    episode) and Triangular, mean over the curve's own evaluation episodes (episode i reset with
    ``seed + i`` on the same env), labelled with their value."""
    import gymnasium as gym

    from halffold.agents import rollout
    from halffold.baselines import Random, Triangular

    env = gym.make("HalfFold-v0", **env_kwargs)
    out = {}
    try:
        for name, make in (("Random", lambda s: Random(env, seed=s)), ("Triangular", lambda s: Triangular(env))):
            ious = [rollout(env, make(seed + i), seed=seed + i).final_iou for i in range(episodes)]
            mean = float(sum(ious) / len(ious))
            out[f"{name} ({mean:.3f}, the same {episodes} eval episodes)"] = mean
    finally:
        env.close()
    return out


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Trains, writes ``cfg.out`` (``policy.{safetensors,json}``, ``checkpoints/``, ``tb/``,
    ``curve.png``, ``summary.json``) and returns the summary. The curve's reference lines are
    Random and Triangular on the curve's own evaluation episodes (:func:`references`)."""
    import stable_baselines3
    import torch
    from stable_baselines3.common.callbacks import CallbackList, EveryNTimesteps

    import halffold
    from halffold.rl import checkpoint, hyperparams
    from halffold.rl.build import build_model, make_env
    from halffold.rl.callbacks import FinalIouEval, SaveCheckpoint
    from halffold.rl.curve import plot_curve

    if cfg.threads is not None:
        torch.set_num_threads(cfg.threads)
    hp = hyperparams.apply_overrides(hyperparams.load(cfg.algo), cfg.overrides)
    bad = hyperparams.invalid_keys(cfg.algo, hp, cfg.obs)
    if bad:
        raise ValueError(f"not {cfg.algo.upper()} hyperparameters: {', '.join(bad)}")
    hyperparams.sb3_kwargs(hp)  # resolves the names (activation, features extractor): a bad one fails here
    steps = int(cfg.steps if cfg.steps is not None else hp["n_timesteps"])
    envs = int(cfg.envs if cfg.envs is not None else hp["n_envs"])
    hp["n_timesteps"], hp["n_envs"] = steps, envs
    if "obs_mode" in cfg.env:
        raise ValueError("give the observation mode as obs, not in env")
    env_kwargs = dict(cfg.env, obs_mode=cfg.obs)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    saved = {
        "algo": cfg.algo,
        "env_id": hyperparams.ENV_ID,
        "env_kwargs": env_kwargs,
        "hyperparams": hp,
        "seed": cfg.seed,
    }

    model = build_model(
        cfg.algo,
        hp,
        num_envs=envs,
        seed=cfg.seed,
        env_kwargs=env_kwargs,
        device=cfg.device,
        tensorboard_log=str(out / "tb"),
        verbose=cfg.verbose,
    )
    eval_env = make_env(cfg.eval_episodes, cfg.eval_seed, env_kwargs)
    evaluation = FinalIouEval(
        eval_env, seed=cfg.eval_seed, n_eval_episodes=cfg.eval_episodes, eval_freq=max(cfg.eval_every // envs, 1)
    )
    every = cfg.checkpoint_every or cfg.eval_every
    callbacks = CallbackList([evaluation, EveryNTimesteps(every, SaveCheckpoint(out / "checkpoints", saved))])

    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callbacks, tb_log_name=cfg.algo, progress_bar=False)
    wall = time.perf_counter() - start
    eval_in_training = evaluation.seconds
    final = evaluation.evaluate()
    checkpoint.save(model, out, saved)

    summary = {
        "algo": cfg.algo,
        "obs": cfg.obs,
        "env_steps": int(model.num_timesteps),
        "envs": envs,
        "seed": cfg.seed,
        "device": str(model.device),
        "torch_threads": torch.get_num_threads(),
        "wall_s": wall,
        "env_steps_per_s": model.num_timesteps / wall,
        "eval_s": eval_in_training,
        "train_env_steps_per_s": model.num_timesteps / max(wall - eval_in_training, 1e-9),
        "final_iou": final["mean_final_iou"],
        "final_iou_std": final["std_final_iou"],
        "best_final_iou": max(r["mean_final_iou"] for r in evaluation.curve),
        "eval": {
            "episodes": cfg.eval_episodes,
            "seeds": [cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes - 1],
            "deterministic": True,
        },
        "curve": evaluation.curve,
        "hyperparams": hp,
        "config": asdict(cfg),
        "versions": {
            "halffold": halffold.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
        },
    }
    summary["references"] = references(env_kwargs, cfg.eval_seed, cfg.eval_episodes)
    plot_curve(
        evaluation.curve,
        out / "curve.png",
        f"{cfg.algo.upper()} on HalfFold-v0 ({cfg.obs}, {envs} envs, seed {cfg.seed})",
        summary["references"],
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    model.env.close()
    eval_env.close()
    return summary
