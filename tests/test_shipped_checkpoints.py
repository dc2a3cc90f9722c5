"""The shipped checkpoints do their job: each check below is one that an untrained model of the
same architecture fails (the numbers of both are in the comments, measured on the project's CPU),
but for the critic's ranking of candidates (see below).

- AdaFold (``small``) folds two suite folds far better than Triangular (candidates = 20);
- ``small`` and ``small-nl`` predict where a Triangular fold moves the cloth better than "it does
  not move" does;
- the camera-mode AdaFold plans on points that lie on the cloth's upper half;
- the DDPG-Critic critic, called directly, ranks the move toward the place above the move away
  from it by a margin (untrained critics of 5 seeds: differences below 0.015, either way), and the
  candidates it ranks high fold better than those it ranks low (a critic whose order is reversed
  fails this; an untrained critic's order is close to linear in the action and passes it for 4 of
  those 5 seeds, so the margin is the check that catches an untrained critic).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

import halffold  # noqa: E402,F401  (registers HalfFold-v0)
from halffold.bench import runner  # noqa: E402
from halffold.learn.entries import CHECKPOINTS  # noqa: E402

#: The checkpoints under test (module-level, so that a check can be pointed at another model).
SMALL: Path = CHECKPOINTS["small"]
CRITIC: Path | None = None  # None: the shipped critic


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def _fold(spec: str, fold: str, track: str = "sim") -> float:
    (task,) = runner.tasks([runner.parse_agent(spec)], [track], [fold])
    return float(runner.run_fold(task)["final_iou"])


@pytest.mark.parametrize("fold", ["train-00", "train-05"])
def test_adafold_small_beats_triangular(fold: str) -> None:
    # Shipped small: 0.808 and 0.799; an untrained model: 0.534 and 0.603; Triangular: 0.361 and 0.338.
    adafold = _fold(f"adafold,candidates=20,model={SMALL}", fold)
    triangular = _fold("triangular", fold)
    assert adafold >= triangular + 0.3, (adafold, triangular)


def _prediction_errors(cls: Any, model: Path, steps: int = 6) -> tuple[float, float]:
    """Mean point error (m) of the model's prediction of the cloud after ``steps`` Triangular moves
    from the reset of seed 0, and that of predicting no motion at all."""
    from halffold.baselines import Triangular

    env = gym.make("HalfFold-v0")
    agent = cls(env, str(model), seed=0, candidates=4, threads=1)
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    triangular = Triangular(env)
    triangular.reset(obs, info)
    v = float(env.unwrapped._core.action_norm)
    actions, grippers = [], []
    for _ in range(steps):
        a = np.asarray(triangular.act(obs, info), np.float32)
        obs, _r, _t, _tr, info = env.step(a)
        actions.append(a * v)
        grippers.append(np.asarray(info["gripper"], np.float32))
    truth = agent._cloud(obs)
    pos, grip = agent._frames[-1]
    with torch.no_grad():
        z = agent.encode()  # None for a model without z
        predicted = agent.model.predict_candidates(
            torch.as_tensor(pos),
            torch.as_tensor(grip),
            torch.as_tensor(np.stack(actions))[None],
            torch.as_tensor(np.stack(grippers))[None],
            torch.tensor([steps]),
            z,
        )[0, -1].numpy()
    env.close()
    error = float(np.linalg.norm(predicted - truth, axis=-1).mean())
    static = float(np.linalg.norm(pos - truth, axis=-1).mean())
    return error, static


@pytest.mark.parametrize("which", sorted(CHECKPOINTS))
def test_the_shipped_models_predict_a_fold(which: str) -> None:
    from halffold.learn.agents import AdaFold, AdaFoldNL

    # After 6 steps: small 20.5 mm against 56.2 mm for "no motion" (untrained: 70.5 mm); small-nl
    # (the whole cloud) 13.0 mm against 27.1 mm (untrained: 48.4 mm).
    cls = AdaFoldNL if which == "small-nl" else AdaFold
    error, static = _prediction_errors(cls, CHECKPOINTS[which])
    print(f"{which}: {1000 * error:.1f} mm against {1000 * static:.1f} mm for no motion")
    assert error < 0.6 * static, (error, static)


def test_camera_adafold_plans_on_the_upper_half() -> None:
    from halffold.learn.agents import AdaFold

    camera, particles = gym.make("HalfFold-v0", obs_mode="camera"), gym.make("HalfFold-v0")
    agent = AdaFold(camera, str(SMALL), seed=0, candidates=4, threads=1)
    obs, _ = camera.reset(seed=0)
    seen = agent._cloud(obs)
    truth_obs, _ = particles.reset(seed=0)
    truth = truth_obs["points"][truth_obs["labels"] == 1]
    d = np.linalg.norm(seen[:, None] - truth[None], axis=-1)
    # Chamfer distance 3.3 mm each way; points drawn uniformly in the upper half's bounding box: 6.2 mm.
    assert seen.shape == (agent.num_points, 3)
    assert d.min(axis=1).mean() < 0.0045 and d.min(axis=0).mean() < 0.0045
    camera.close()
    particles.close()


def _critic() -> Any:
    from halffold.rl.critic_agent import SHIPPED, load

    model, _ = load(CRITIC or SHIPPED)
    return model.critic


def _q(critic: Any, obs: dict[str, Any], first: np.ndarray) -> np.ndarray:
    """Q of first actions (in [-1, 1] units) from ``obs``: the critic network called directly."""
    n = len(first)
    batch = {k: torch.as_tensor(np.repeat(np.asarray(obs[k])[None], n, axis=0)) for k in critic.observation_space}
    with torch.no_grad():
        (q,) = critic(batch, torch.as_tensor(np.clip(first, -1, 1), dtype=torch.float32))
    return q.numpy().reshape(n)


def test_the_critic_prefers_the_move_toward_the_place() -> None:
    critic = _critic()
    env = gym.make("HalfFold-v0")
    obs, _ = env.reset(seed=0)
    d = np.asarray(obs["place"], np.float64) - np.asarray(obs["gripper"], np.float64)
    toward = d / np.linalg.norm(d)
    q = _q(critic, obs, np.stack([toward, -toward]).astype(np.float32))
    # Shipped: 0.705 toward against 0.592 away.
    assert q[0] > q[1] + 0.05, q
    env.close()


def test_the_critic_ranks_good_candidates_above_bad_ones() -> None:
    from halffold.agents import rollout
    from halffold.rl.critic_agent import CriticAgent

    critic = _critic()
    env = gym.make("HalfFold-v0")
    n = 20

    def executing(k: int | None) -> CriticAgent:
        """DDPG-Critic (select=sequence) told that candidate ``k`` is the best."""
        agent = CriticAgent(env, critic, seed=0, candidates=n)
        if k is not None:
            agent._q = lambda obs, first: np.eye(n, dtype=np.float32)[k]  # type: ignore[method-assign]
        return agent

    probe = executing(None)
    obs, info = env.reset(seed=0)
    probe.reset(obs, info)
    actions = np.asarray(probe.planner.ask(np.asarray(info["gripper"], np.float32))[0])
    q = _q(critic, obs, actions[:, 0] / float(env.unwrapped._core.action_norm))
    order = np.argsort(q)
    iou = {int(k): rollout(env, executing(int(k)), seed=0).final_iou for k in (*order[:4], *order[-4:])}
    low, high = np.mean([iou[int(k)] for k in order[:4]]), np.mean([iou[int(k)] for k in order[-4:]])
    # Shipped: the 4 highest-Q candidates fold to 0.434 on average, the 4 lowest to 0.208.
    assert high > low + 0.1, (high, low, iou)
    env.close()
