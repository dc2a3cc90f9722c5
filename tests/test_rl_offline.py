"""DDPG-Critic's offline pieces: the replay buffer filled from a `halffold collect` dataset holds its
transitions, the per-point critic reads Q from the first point, and a tiny offline run lowers the
critic loss (small cloth, one thread)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("h5py")
torch = pytest.importorskip("torch")

from halffold.rl import offline  # noqa: E402
from halffold.rl.critic import PerPointCritic  # noqa: E402

SMALL = {"cloth": {"resolution": 9}}


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from halffold.data.collect import collect

    path = tmp_path_factory.mktemp("rl_offline") / "tiny.h5"
    collect(path, 6, steps=4, seed=0, num_envs=2, cloth=SMALL["cloth"], progress=False)
    return path


def _model(n: int) -> object:
    return offline.make_model(
        buffer_size=n,
        env_kwargs=SMALL,
        seed=0,
        critic_hidden=16,
        learning_rate=3e-3,
        batch_size=16,
        policy_kwargs={"net_arch": [16, 16]},
    )


def test_buffer_holds_the_datasets_transitions(dataset: Path) -> None:
    import h5py

    with h5py.File(dataset, "r") as f:
        total = int(f["traj/length"][:].sum())
        v = float(f.attrs["action_norm"])
        first = int(f["traj/start"][1]), int(f["traj/length"][1])
        frames = {k: f[f"frames/{k}"][:] for k in ("points", "gripper", "action", "iou")}
        labels = f["traj/labels"][1]
    model = _model(total)
    assert offline.fill_replay_buffer(model, dataset) == total
    buf = model.replay_buffer
    assert buf.size() == total and buf.full
    # trajectory 1's first transition, at row length[0]
    s, k = first
    row = _trajs(dataset)[0][1]
    obs = {key: buf.observations[key][row, 0] for key in buf.observations}
    np.testing.assert_array_equal(obs["points"], frames["points"][s])
    np.testing.assert_array_equal(obs["labels"], labels)
    np.testing.assert_array_equal(obs["gripper"], frames["gripper"][s])
    assert obs["step"] == 0
    np.testing.assert_array_equal(buf.next_observations["points"][row, 0], frames["points"][s + 1])
    np.testing.assert_allclose(buf.actions[row, 0], frames["action"][s] / v, rtol=1e-6)
    assert buf.rewards[row, 0] == pytest.approx(frames["iou"][s + 1] - frames["iou"][s])
    assert not buf.dones[row, 0] and buf.dones[row + k - 1, 0]
    assert np.all(np.abs(buf.actions[:total]) <= 1.0)
    # the returns telescope: each trajectory's rewards sum to final IoU - initial IoU
    assert buf.rewards[:total, 0].sum() == pytest.approx(
        sum(frames["iou"][st + ln] - frames["iou"][st] for st, ln in _trajs(dataset)), abs=1e-4
    )


def _trajs(path: Path) -> list[tuple[int, int]]:
    import h5py

    with h5py.File(path, "r") as f:
        return [(int(a), int(b)) for a, b in zip(f["traj/start"][:], f["traj/length"][:])]


def test_critic_reads_the_first_point_and_takes_the_action_per_point() -> None:
    model = _model(10)
    critic = model.critic
    assert isinstance(critic, PerPointCritic) and critic.n_critics == 1
    obs = {k: torch.as_tensor(v) for k, v in model.env.reset().items()}  # a batch of one
    a = torch.zeros(1, 3)
    (q,) = critic(obs, a)
    assert q.shape == (1, 1)
    x = critic.point_inputs(obs, a)
    assert x.shape == (1, obs["points"].shape[1], 14)
    torch.testing.assert_close(critic.q1_forward(obs, a), q)
    assert not torch.equal(critic.q1_forward(obs, torch.ones(1, 3)), q)
    later = dict(obs, step=obs["step"] + 5)  # the steps left enter the value
    assert not torch.equal(critic.q1_forward(later, a), q)


def test_offline_training_lowers_the_critic_loss(dataset: Path) -> None:
    total = sum(ln for _, ln in _trajs(dataset))
    model = _model(total)
    offline.fill_replay_buffer(model, dataset)
    losses = offline.train_offline(model, 200, 16, chunk=20)
    assert len(losses) == 10 and all(np.isfinite(losses))
    assert np.mean(losses[-3:]) < losses[0]


def test_offline_command_writes_a_critic_the_bench_agent_runs(
    dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    import gymnasium as gym
    from halffold.agents import rollout
    from halffold.agents.registry import resolve
    from halffold.cli import main

    out = tmp_path / "critic"
    assert (
        main(
            [
                "rl",
                "offline",
                "--data",
                str(dataset),
                "--out",
                str(out),
                "--env",
                json.dumps(SMALL),
                "--buffer",
                "100",
                "--gradient-steps",
                "20",
                "--batch",
                "8",
                "--critic-hidden",
                "8",
                "--log-every",
                "10",
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert "critic loss" in captured.out
    assert f"{out} does not exist: creating it (and its missing parents)" in captured.err
    record = json.loads((out / "train.json").read_text())
    assert len(record["critic_loss"]) == 2
    entry = resolve("ddpg-critic")
    assert entry.unavailable({"checkpoint": str(tmp_path / "none")}) is not None
    assert entry.unavailable({"checkpoint": str(out)}) is None
    env = gym.make("HalfFold-v0", **SMALL)
    agent = entry.factory(env, 0, checkpoint=str(out), candidates=8)
    agent.planner = _Recording(agent.planner)
    result = rollout(env, agent, seed=0)
    assert np.all(np.abs(result.actions) <= 1.0)
    # The bench's agent executes the candidate that the written critic, called directly, values most.
    from halffold.rl.critic_agent import load

    written, _ = load(out)
    v = float(env.unwrapped._core.action_norm)
    first_actions, _ = agent.planner.asked[0]
    best = int(np.argmax(_critic_q(written.critic, env, first_actions[:, 0] / v)))
    np.testing.assert_allclose(result.actions[0] * v, first_actions[best, 0], atol=1e-6)
    env.close()


def _critic_q(critic: object, env: object, first: np.ndarray) -> np.ndarray:
    """Q of each first action (in [-1, 1] units) at the reset of seed 0, from the critic network
    itself (its ``forward``; not the agent's scoring)."""
    obs, _ = env.reset(seed=0)
    n = len(first)
    batch = {k: torch.as_tensor(np.repeat(np.asarray(obs[k])[None], n, axis=0)) for k in critic.observation_space}
    with torch.no_grad():
        (q,) = critic(batch, torch.as_tensor(np.clip(first, -1, 1), dtype=torch.float32))
    return q.numpy().reshape(n)


class _Recording:
    """Forwards to the planner and keeps what each ``ask`` returned."""

    def __init__(self, planner: object) -> None:
        self._planner = planner
        self.asked: list[tuple[np.ndarray, np.ndarray]] = []

    def ask(self, gripper: np.ndarray) -> tuple:
        actions, paths, lengths, h = self._planner.ask(gripper)
        self.asked.append((np.asarray(actions), np.asarray(lengths)))
        return actions, paths, lengths, h

    def __getattr__(self, name: str) -> object:
        return getattr(self._planner, name)


@pytest.mark.parametrize("select", ["best", "sequence"])
def test_critic_agent_executes_the_highest_q(select: str) -> None:
    import gymnasium as gym
    from halffold.agents import rollout
    from halffold.rl.critic_agent import CriticAgent

    env = gym.make("HalfFold-v0", **SMALL)
    model = _model(10)
    agent = CriticAgent(env, model.critic, seed=0, select=select, candidates=8)
    agent.planner = _Recording(agent.planner)
    result = rollout(env, agent, seed=0)
    v = float(env.unwrapped._core.action_norm)
    executed = np.asarray(result.actions) * v
    first_actions, lengths = agent.planner.asked[0]
    best = int(np.argmax(_critic_q(model.critic, env, first_actions[:, 0] / v)))
    np.testing.assert_allclose(executed[0], first_actions[best, 0], atol=1e-6)
    if select == "sequence":  # planned once, then the chosen candidate whole
        assert len(agent.planner.asked) == 1
        n = int(lengths[best])
        np.testing.assert_allclose(executed[:n], first_actions[best, :n], atol=1e-6)
    else:  # re-planned at every planned step
        assert len(agent.planner.asked) == min(len(result.actions), agent.config["planned_steps"])
    with pytest.raises(ValueError, match="select"):
        CriticAgent(env, model.critic, select="worst")
    env.close()
