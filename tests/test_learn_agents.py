"""halffold train on tiny data, and the AdaFold agents planning with the models it writes."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")
pytest.importorskip("safetensors")

from halffold.agents import Agent, rollout  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.learn.agents import SHIPPED, AdaFold, AdaFoldNL, AdaFoldOL  # noqa: E402
from halffold.learn.model import load  # noqa: E402
from halffold.learn.train import Augment, TrainConfig, train  # noqa: E402

CLOTH = {"resolution": 9}
TINY = {
    "sa1": [8, 8],
    "sa2": [8, 8],
    "global": [16],
    "fp3": [8],
    "fp2": [8],
    "fp1": [8],
    "head": [8],
    "rnn": 8,
    "z_mlp": 8,
    "z_dim": 4,
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("learn")
    collect(d / "train.h5", 8, seed=0, num_envs=4, cloth=CLOTH, progress=False)
    collect(d / "val.h5", 2, seed=1000, num_envs=2, cloth=CLOTH, progress=False)
    out = {}
    for name, labels in (("labels", True), ("nolabels", False)):
        cfg = TrainConfig(
            data=str(d / "train.h5"),
            val_data=str(d / "val.h5"),
            out=str(d / name),
            epochs=4,
            samples_per_epoch=96,
            batch=16,
            lr=3e-3,
            labels=labels,
            threads=1,
            progress=False,
            augment=Augment(noise=0.0),
            model=TINY,
        )
        train(cfg)
        out[name] = d / name / "model.safetensors"
    return out


def test_training_lowers_the_loss_and_records_itself(runs: dict[str, Path]) -> None:
    meta = json.loads(runs["labels"].with_suffix(".json").read_text())
    hist = meta["history"]
    assert len(hist) == 4 and meta["stopped"] == "epochs"
    assert min(h["val_loss"] for h in hist[1:]) < hist[0]["val_loss"]
    assert hist[-1]["train_loss"] < hist[0]["train_loss"]
    assert meta["best"]["val_loss"] == min(h["val_loss"] for h in hist)
    assert meta["train"]["val_seeds"] == [1000, 1001] and meta["train"]["train_seeds"] == [0, 7]
    assert (runs["labels"].parent / "tb").is_dir()
    assert meta["model"]["num_points"] == 36 and load(runs["nolabels"]).config["num_points"] == 81


def _assert_placed(env: gym.Env, result: object) -> None:
    """The fold ended by placing the corner (within the place tolerance, before the step limit)."""
    task = env.unwrapped.config["task"]
    obs, _ = env.reset(seed=0)
    assert len(result.actions) < task["max_steps"]
    assert np.linalg.norm(result.grippers[-1] - obs["place"]) <= task["place_tolerance"]


@pytest.mark.parametrize("cls", [AdaFold, AdaFoldOL])
def test_adafold_plans_a_whole_fold(runs: dict[str, Path], cls: type) -> None:
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    agent = cls(env, runs["labels"], seed=0, candidates=8, threads=1)
    assert isinstance(agent, Agent)
    result = rollout(env, agent, seed=0)
    assert len(result.actions) >= 12
    assert np.all(np.linalg.norm(result.actions[:12], axis=1) <= 1.0 + 1e-5)
    _assert_placed(env, result)
    # The model drives the plan: the same planner on other weights plans another first move.
    other = load(runs["labels"])
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in other.parameters():
            p.add_(0.5 * torch.randn(p.shape, generator=gen))
    moved = cls(env, other, seed=0, candidates=8, threads=1)
    obs, info = env.reset(seed=0)
    moved.reset(obs, info)
    assert not np.allclose(moved.act(obs, info), result.actions[0], atol=1e-4)
    # the model runs once per control step: every step when closed loop, once when open loop
    assert len(agent.model_seconds) == (1 if cls is AdaFoldOL else 12)
    again = cls(env, runs["labels"], seed=0, candidates=8, threads=1)
    np.testing.assert_array_equal(rollout(env, again, seed=0).actions, result.actions)


def test_adafold_reads_the_history_into_z(runs: dict[str, Path]) -> None:
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    agent = AdaFold(env, runs["labels"], seed=0, candidates=4, threads=1)
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    zs = []
    for _ in range(3):
        a = agent.act(obs, info)
        zs.append(agent._z.clone())
        obs, _r, _t, _tr, info = env.step(a)
    assert len(agent._frames) == 3 and len(agent._actions) == 3
    assert not torch.equal(zs[0], zs[2])  # the history changed, so did z


def test_adafold_nl_scores_the_pick_side(runs: dict[str, Path]) -> None:
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    with pytest.raises(ValueError):
        AdaFoldNL(env, runs["labels"])
    agent = AdaFoldNL(env, runs["nolabels"], seed=0, candidates=8, threads=1)
    result = rollout(env, agent, seed=0)
    _assert_placed(env, result)
    # _upper keeps the pick-side points and fills the rest with copies of them
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    pts = torch.as_tensor(obs["points"])[None, None]
    upper = agent._upper(pts)[0, 0].numpy()
    pick_side = obs["points"][:, 1] > 0
    assert set(map(tuple, upper.tolist())) == set(map(tuple, obs["points"][pick_side].tolist()))


def test_adafold_plans_from_camera_clouds(runs: dict[str, Path]) -> None:
    env = gym.make("HalfFold-v0", cloth=CLOTH, obs_mode="camera")
    agent = AdaFold(env, runs["labels"], seed=0, candidates=4, threads=1)
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    assert agent._frames[0][0].shape == (36, 3)
    a = agent.act(obs, info)
    assert a.shape == (3,) and np.isfinite(a).all()


@pytest.mark.skipif(not SHIPPED["small"].exists(), reason="no shipped checkpoint in this checkout")
def test_the_shipped_checkpoint_loads_and_plans_one_step() -> None:
    env = gym.make("HalfFold-v0")
    agent = AdaFold(env, seed=0, candidates=4, threads=1)
    assert agent.model.config["size"] == "small"
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    a = agent.act(obs, info)
    assert a.shape == (3,) and np.isfinite(a).all() and 0.0 < np.linalg.norm(a) <= 1.0 + 1e-5


def test_an_ensemble_plans_on_the_mean_of_its_members_costs(runs: dict[str, Path]) -> None:
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    other = load(runs["labels"])
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for p in other.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=gen))
    ensemble = AdaFold(env, [runs["labels"], other], seed=0, candidates=8, threads=1)
    alone = [AdaFold(env, m, seed=0, candidates=8, threads=1) for m in (runs["labels"], other)]
    obs, info = env.reset(seed=0)
    for agent in (ensemble, *alone):
        agent.reset(obs, info)
    p = ensemble.mppi.planner
    actions, paths, _lengths, _h = p.ask(np.asarray(info["gripper"], np.float32))
    upper = ensemble._predict(obs, info, actions, paths)
    assert upper.shape[0] == 2  # one prediction per member, each with its own z
    for member, agent in zip(upper, alone):
        np.testing.assert_array_equal(member, agent._predict(obs, info, actions, paths))
    costs = [p.cost(member, ensemble.mppi.bottom, ensemble.mppi.hull) for member in upper]
    np.testing.assert_allclose(ensemble.mppi.cost(upper), (costs[0] + costs[1]) / 2, rtol=1e-6)
    assert not np.allclose(costs[0], costs[1])
    # an ensemble of one model twice plans exactly as the model alone
    twice = AdaFold(env, f"{runs['labels']}+{runs['labels']}", seed=0, candidates=8, threads=1)
    once = AdaFold(env, runs["labels"], seed=0, candidates=8, threads=1)
    np.testing.assert_array_equal(rollout(env, twice, seed=0).actions, rollout(env, once, seed=0).actions)


def test_an_ensemble_setting_names_a_missing_member(runs: dict[str, Path]) -> None:
    from halffold.agents.registry import AgentUnavailable
    from halffold.learn.entries import ADAFOLD, members

    assert members(f"small-v3+{runs['labels']}") == ["small-v3", str(runs["labels"])]
    assert members(str(runs["labels"])) == [str(runs["labels"])]
    missing = f"{runs['labels']}+no/such/model.safetensors"
    assert "no/such/model.safetensors is missing" in ADAFOLD.unavailable({"model": missing})
    with pytest.raises(AgentUnavailable, match="no/such"):
        ADAFOLD.factory(gym.make("HalfFold-v0", cloth=CLOTH), 0, model=missing)
    assert "no empty member" in ADAFOLD.unavailable({"model": "small-v3+"})
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    with pytest.raises(ValueError, match="labels=True"):
        AdaFold(env, [runs["labels"], runs["nolabels"]])
