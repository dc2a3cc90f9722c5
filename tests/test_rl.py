"""halffold rl: shipped hyperparameters, train -> checkpoint -> eval, and the loaded policy acting
like the trained one (small cloth, tiny networks, a few hundred steps)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("safetensors")
torch = pytest.importorskip("torch")

from halffold.cli import main  # noqa: E402
from halffold.rl import checkpoint, hyperparams  # noqa: E402
from halffold.rl.agent import PolicyAgent, check, make_agent  # noqa: E402
from halffold.rl.build import build_model  # noqa: E402

SMALL = {"cloth": {"resolution": 9}}
TINY = {"policy_kwargs": {"net_arch": [16, 16]}}


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def _tiny(algo: str) -> dict[str, Any]:
    hp = hyperparams.load(algo)
    hp["policy_kwargs"] = dict(hp.get("policy_kwargs", {}), **TINY["policy_kwargs"])
    if algo == "ppo":
        hp.update(n_steps=16, batch_size=32, n_epochs=1)
    else:
        hp.update(buffer_size=500, learning_starts=20, batch_size=16)
    return hp


@pytest.mark.parametrize("algo", hyperparams.ALGOS)
def test_hyperparameter_files_name_only_sb3_kwargs(algo: str) -> None:
    text = (Path(hyperparams.__file__).parent / "hyperparams" / f"{algo}.json").read_text()
    hp = json.loads(text)[hyperparams.ENV_ID]
    assert hp["n_timesteps"] > 0 and hp["n_envs"] > 0
    for obs in hyperparams.POLICIES:
        assert hyperparams.invalid_keys(algo, hp, obs) == []
    # and SB3 takes them (a small buffer keeps this cheap)
    if "buffer_size" in hp:
        hp["buffer_size"] = 100
    model = build_model(algo, hp, num_envs=2, seed=0, env_kwargs=dict(SMALL, obs_mode="particles"))
    assert type(model).__name__ == algo.upper()
    model.env.close()


def test_invalid_keys_are_reported() -> None:
    hp = hyperparams.apply_overrides(hyperparams.load("sac"), ["n_step=5", "policy_kwargs.layers=[4]"])
    assert hyperparams.invalid_keys("sac", hp) == ["n_step", "policy_kwargs.layers"]
    with pytest.raises(ValueError, match="n_step"):
        from halffold.rl.train import TrainConfig, train

        train(TrainConfig(algo="sac", steps=10, overrides=["n_step=5"], out="/nonexistent/never-written"))


def test_overrides_parse_json_values() -> None:
    hp = hyperparams.apply_overrides(
        {"policy_kwargs": {"net_arch": [8]}}, ["batch_size=32", "ent_coef=auto", "policy_kwargs.net_arch=[4, 4]"]
    )
    assert hp == {"batch_size": 32, "ent_coef": "auto", "policy_kwargs": {"net_arch": [4, 4]}}


def test_train_writes_a_checkpoint_that_eval_loads(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sac"
    argv = [
        "rl",
        "train",
        "--algo",
        "sac",
        "--steps",
        "240",
        "--envs",
        "4",
        "--out",
        str(out),
        "--env",
        json.dumps(SMALL),
        "--eval-every",
        "120",
        "--eval-episodes",
        "2",
        "--threads",
        "1",
        "--hp",
        "learning_starts=40",
        "--hp",
        "batch_size=16",
        "--hp",
        "policy_kwargs.net_arch=[16,16]",
    ]
    assert main(argv) == 0
    assert "final IoU" in capsys.readouterr().out
    for name in ("policy.safetensors", "policy.json", "summary.json", "curve.png"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["step_120", "step_240"]
    assert any((out / "tb").rglob("events.out.tfevents.*"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 240 and summary["env_steps_per_s"] > 0 and summary["wall_s"] > 0
    assert [r["timesteps"] for r in summary["curve"]] == [0, 120, 240]
    assert summary["final_iou"] == summary["curve"][-1]["mean_final_iou"]  # the saved policy's evaluation
    # The curve's reference lines: Random and Triangular on the curve's own evaluation episodes.
    from halffold.agents import rollout
    from halffold.baselines import Triangular

    ref_env = gym.make("HalfFold-v0", **SMALL)
    triangular = rollout(ref_env, Triangular(ref_env), seed=1_000_000).final_iou
    ref_env.close()
    (tri_label,) = [k for k in summary["references"] if k.startswith("Triangular")]
    assert summary["references"][tri_label] == pytest.approx(triangular, abs=1e-6)
    assert tri_label == f"Triangular ({triangular:.3f}, the same 2 eval episodes)"
    assert any(k.startswith("Random (") for k in summary["references"])
    config = checkpoint.load_config(out)
    assert config["algo"] == "sac" and config["env_kwargs"] == dict(SMALL, obs_mode="particles")

    assert main(["rl", "eval", "--checkpoint", str(out), "--episodes", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 2 and len(result["final_ious"]) == 2
    # the eval env is the training one, and the policy is deterministic: the final evaluation's score
    assert result["mean_final_iou"] == pytest.approx(summary["final_iou"], abs=1e-6)


def _observations(obs_mode: str, n: int = 6) -> list[Any]:
    env = gym.make("HalfFold-v0", obs_mode=obs_mode, **SMALL)
    obs, _ = env.reset(seed=3)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(n - 1):
        obs, _, terminated, _, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        out.append(obs)
        if terminated:
            break
    env.close()
    return out


@pytest.mark.parametrize(
    ("algo", "obs_mode"),
    [("sac", "particles"), ("td3", "particles_flat"), ("ppo", "particles"), ("ddpg", "particles_flat")],
)
def test_loaded_policy_acts_like_the_trained_one(tmp_path: Path, algo: str, obs_mode: str) -> None:
    env_kwargs = dict(SMALL, obs_mode=obs_mode)
    hp = _tiny(algo)
    model = build_model(algo, hp, num_envs=2, seed=1, env_kwargs=env_kwargs)
    model.learn(64)
    checkpoint.save(model, tmp_path, {"algo": algo, "env_kwargs": env_kwargs, "hyperparams": hp})
    agent = make_agent(None, 0, checkpoint=str(tmp_path))
    assert agent.policy is not model.policy
    for obs in _observations(obs_mode):
        batch = {k: np.asarray(v)[None] for k, v in obs.items()} if isinstance(obs, dict) else obs[None]
        expected = np.asarray(model.predict(batch, deterministic=True)[0], np.float32).reshape(3)
        action = agent.act(obs, {})
        assert action.dtype == np.float32 and action.shape == (3,)
        assert np.all(np.abs(action) <= 1.0)
        np.testing.assert_array_equal(action, np.clip(expected, -1, 1))
    model.env.close()


def test_flat_policy_takes_dict_observations(tmp_path: Path) -> None:
    env_kwargs = dict(SMALL, obs_mode="particles_flat")
    hp = _tiny("sac")
    model = build_model("sac", hp, num_envs=1, seed=0, env_kwargs=env_kwargs)
    checkpoint.save(model, tmp_path, {"algo": "sac", "env_kwargs": env_kwargs, "hyperparams": hp})
    agent = PolicyAgent.load(tmp_path)
    for flat, dict_obs in zip(_observations("particles_flat"), _observations("particles")):
        np.testing.assert_array_equal(agent._batch(dict_obs), flat[None])
        np.testing.assert_array_equal(agent.act(dict_obs, {}), agent.act(flat, {}))
    model.env.close()


def test_bench_entry(tmp_path: Path) -> None:
    from halffold.agents.registry import load

    entry = load("halffold.rl.agent:make_agent")
    assert entry.factory is make_agent
    assert "checkpoint=DIR" in (check({}) or "")
    assert "not a" in (check({"checkpoint": str(tmp_path)}) or "")


def test_not_a_checkpoint(tmp_path: Path) -> None:
    from halffold.nn.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match="not a halffold rl checkpoint"):
        checkpoint.load_config(tmp_path)


def test_registered_in_the_bench(tmp_path: Path) -> None:
    from halffold.agents.registry import resolve

    entry = resolve("rl")
    assert "checkpoint=DIR" in (entry.unavailable({}) or "")
    env_kwargs = dict(SMALL, obs_mode="particles")
    hp = _tiny("sac")
    model = build_model("sac", hp, num_envs=1, seed=0, env_kwargs=env_kwargs)
    import torch

    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():  # weights of its own (not the seed's init), so that loading them is what is checked
        for p in model.policy.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=gen))
    checkpoint.save(model, tmp_path, {"algo": "sac", "env_kwargs": env_kwargs, "hyperparams": hp})
    model.env.close()  # the policy still predicts
    assert entry.unavailable({"checkpoint": str(tmp_path)}) is None
    from halffold.agents import rollout

    env = gym.make("HalfFold-v0", **SMALL)
    result = rollout(env, entry.factory(env, 0, checkpoint=str(tmp_path)), seed=0)
    # The bench's agent acts as the trained SB3 model does, step for step.
    obs, _ = env.reset(seed=0)
    for action in result.actions:
        expected, _ = model.predict({k: np.asarray(v)[None] for k, v in obs.items()}, deterministic=True)
        np.testing.assert_allclose(action, np.clip(np.asarray(expected).reshape(3), -1, 1), atol=1e-6)
        obs, *_ = env.step(action)
    env.close()
