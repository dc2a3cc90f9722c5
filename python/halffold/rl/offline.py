"""DDPG-Critic's offline training: SB3's DDPG with the per-point critic
(:class:`~halffold.rl.critic.PerPointCriticPolicy`), its replay buffer filled with ``replay_buffer.add``
from the HDF5 dataset of ``halffold collect`` (docs/DATA.md), and ``model.train(gradient_steps,
batch_size)`` with no env interaction. The env's reward: the change of fold IoU."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Transition", "transitions", "make_model", "fill_replay_buffer", "train_offline"]

Transition = tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray, float, bool]


def _obs(points: np.ndarray, labels: np.ndarray, gripper: np.ndarray, place: np.ndarray, step: int) -> dict[str, Any]:
    return {
        "points": points.astype(np.float32),
        "labels": labels.astype(np.int8),
        "gripper": gripper.astype(np.float32),
        "place": place.astype(np.float32),
        "step": np.int64(step),
    }


def transitions(path: str | Path, max_trajectories: int | None = None) -> Iterator[Transition]:
    """``(obs, next_obs, action, reward, done)`` of every action in the dataset (read through
    :class:`halffold.data.schema.Trajectories`, which checks its format), in the env's ``particles``
    observation format; actions in [-1, 1] (the stored metres / v), rewards the change of fold IoU,
    ``done`` on a trajectory's last action (the env terminates there)."""
    from halffold.data.schema import Trajectories

    data = Trajectories.load(path)
    v = data.action_norm
    n = len(data) if max_trajectories is None else min(len(data), max_trajectories)
    for i in range(n):
        s, k = int(data.start[i]), int(data.length[i])
        pts, grip = data.points[s : s + k + 1], data.gripper[s : s + k + 1]
        act, iou, step = data.action[s : s + k], data.iou[s : s + k + 1], data.step[s : s + k + 1]
        for t in range(int(data.first_window[i]), k):  # a branch's first steps are its parent's
            obs = _obs(pts[t], data.labels[i], grip[t], data.place[i], int(step[t]))
            nxt = _obs(pts[t + 1], data.labels[i], grip[t + 1], data.place[i], int(step[t + 1]))
            action = np.clip(act[t] / v, -1.0, 1.0).astype(np.float32)
            yield obs, nxt, action, float(iou[t + 1] - iou[t]), t == k - 1


def make_model(
    *,
    buffer_size: int,
    env_kwargs: dict[str, Any] | None = None,
    seed: int = 0,
    critic_hidden: int = 64,
    device: str = "cpu",
    **kwargs: Any,
) -> Any:
    """SB3 DDPG with the per-point critic on a one-env batch (for its spaces only: training is offline)."""
    from stable_baselines3 import DDPG

    from halffold.rl.build import make_env
    from halffold.rl.critic import PerPointCriticPolicy

    env = make_env(1, seed, dict(env_kwargs or {}, obs_mode="particles"))
    policy_kwargs = dict(kwargs.pop("policy_kwargs", {}), critic_hidden=critic_hidden)
    return DDPG(
        PerPointCriticPolicy,
        env,
        buffer_size=buffer_size,
        learning_starts=0,
        seed=seed,
        device=device,
        policy_kwargs=policy_kwargs,
        **kwargs,
    )


def fill_replay_buffer(model: Any, path: str | Path, max_trajectories: int | None = None) -> int:
    """Adds the dataset's transitions to ``model.replay_buffer`` (``replay_buffer.add``, one env); returns
    how many were added."""
    buf = model.replay_buffer
    n = 0
    for obs, nxt, action, reward, done in transitions(path, max_trajectories):
        batch = {k: np.asarray(v)[None] for k, v in obs.items()}
        nbatch = {k: np.asarray(v)[None] for k, v in nxt.items()}
        buf.add(
            batch,
            nbatch,
            action[None],
            np.array([reward], np.float32),
            np.array([done]),
            [{"TimeLimit.truncated": False}],
        )
        n += 1
    return n


def train_offline(
    model: Any,
    gradient_steps: int,
    batch_size: int,
    *,
    chunk: int = 10,
    progress: bool = False,
    on_chunk: Callable[[int, list[float]], None] | None = None,
) -> list[float]:
    """Runs ``model.train`` (no env interaction) in chunks of ``chunk`` gradient steps; returns each
    chunk's mean critic loss. ``on_chunk(steps_done, losses)`` runs after each chunk (checkpoints);
    ``progress`` shows a bar. Sets an SB3 logger with no output if the model has none."""
    from stable_baselines3.common.logger import Logger
    from tqdm import tqdm

    if getattr(model, "_logger", None) is None:
        model.set_logger(Logger(folder=None, output_formats=[]))
    losses: list[float] = []
    done = 0
    with tqdm(total=gradient_steps, unit="step", disable=not progress, dynamic_ncols=True) as bar:
        while done < gradient_steps:
            g = min(chunk, gradient_steps - done)
            model.train(gradient_steps=g, batch_size=batch_size)
            losses.append(float(model.logger.name_to_value["train/critic_loss"]))
            model.logger.dump(model.num_timesteps)
            done += g
            bar.update(g)
            bar.set_postfix_str(f"critic loss {losses[-1]:.3e}")
            if on_chunk is not None:
                on_chunk(done, losses)
    return losses
