"""halffold.rl.features: the PointNet++ features extractor of the SB3 policies (small cloth, one
torch thread, a few hundred env steps)."""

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
from halffold.rl.build import build_model  # noqa: E402
from halffold.rl.features import PointNetFeatures  # noqa: E402
from stable_baselines3.common.preprocessing import preprocess_obs  # noqa: E402
from stable_baselines3.common.utils import obs_as_tensor  # noqa: E402

SMALL = {"cloth": {"resolution": 9}}
SMALL_NET = {"centres": [32], "radii": [0.05], "k": 8, "sa_dims": [[16, 16]], "global_dims": [32], "features_dim": 32}


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def _env_and_obs(n: int = 4) -> tuple[gym.Env, dict[str, np.ndarray]]:
    """The small env and a batch of ``n`` observations of one episode (random actions)."""
    env = gym.make("HalfFold-v0", **SMALL)
    obs, _ = env.reset(seed=3)
    batch = [obs]
    rng = np.random.default_rng(0)
    while len(batch) < n:
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        batch.append(obs)
        if terminated or truncated:
            obs, _ = env.reset(seed=4)
    return env, {k: np.stack([np.asarray(o[k]) for o in batch]) for k in batch[0]}


def _features(extractor: PointNetFeatures, env: gym.Env, obs: dict[str, np.ndarray]) -> torch.Tensor:
    with torch.no_grad():
        return extractor(preprocess_obs(obs_as_tensor(obs, "cpu"), env.observation_space))


def test_output_shape_and_preprocessed_inputs() -> None:
    env, obs = _env_and_obs()
    torch.manual_seed(0)
    extractor = PointNetFeatures(env.observation_space)
    pre = preprocess_obs(obs_as_tensor(obs, "cpu"), env.observation_space)
    assert pre["step"].shape == (4, 26)  # SB3 gives the extractor the step one-hot
    features = _features(extractor, env, obs)
    assert features.shape == (4, extractor.features_dim) == (4, 128)
    assert torch.isfinite(features).all()
    small = PointNetFeatures(env.observation_space, **SMALL_NET)
    assert _features(small, env, obs).shape == (4, 32)
    two = PointNetFeatures(env.observation_space, centres=[48, 16], radii=[0.03, 0.06], sa_dims=[[16], [32, 32]])
    assert _features(two, env, obs).shape == (4, 128)
    # the same inputs give the same features
    torch.testing.assert_close(_features(extractor, env, obs), features, rtol=0, atol=0)
    env.close()


def test_features_depend_on_the_points_and_the_step() -> None:
    env, obs = _env_and_obs()
    torch.manual_seed(0)
    extractor = PointNetFeatures(env.observation_space)
    base = _features(extractor, env, obs)
    moved = dict(obs, points=obs["points"].copy())
    moved["points"][:, :20, 2] += 0.03  # lift a corner of the cloth
    assert (_features(extractor, env, moved) - base).abs().amax(dim=1).min() > 1e-4
    later = dict(obs, step=np.minimum(obs["step"] + 1, 25))
    assert (_features(extractor, env, later) - base).abs().amax(dim=1).min() > 1e-6
    env.close()


def test_permutation_invariant_where_no_distances_tie() -> None:
    env, obs = _env_and_obs()
    torch.manual_seed(0)
    extractor = PointNetFeatures(env.observation_space)
    rng = np.random.default_rng(1)
    jittered = dict(obs, points=obs["points"] + rng.normal(0, 1e-3, obs["points"].shape).astype(np.float32))
    perm = rng.permutation(obs["points"].shape[1])
    permuted = dict(jittered, points=jittered["points"][:, perm], labels=jittered["labels"][:, perm])
    torch.testing.assert_close(
        _features(extractor, env, permuted), _features(extractor, env, jittered), rtol=1e-5, atol=1e-5
    )
    env.close()


def test_names_resolve_and_are_checked() -> None:
    hp = hyperparams.apply_overrides(
        hyperparams.load("ppo"),
        ["policy_kwargs.features_extractor_class=pointnet", "policy_kwargs.features_extractor_kwargs.k=8"],
    )
    assert hp["policy_kwargs"]["features_extractor_class"] == "pointnet"
    assert hp["policy_kwargs"]["features_extractor_kwargs"] == {"k": 8}
    assert hyperparams.invalid_keys("ppo", hp) == []
    assert hyperparams.invalid_keys("sac", dict(hyperparams.load("sac"), policy_kwargs=hp["policy_kwargs"])) == []
    kwargs = hyperparams.sb3_kwargs(hp)
    assert kwargs["policy_kwargs"]["features_extractor_class"] is PointNetFeatures
    assert hp["policy_kwargs"]["features_extractor_class"] == "pointnet"  # the JSON form is kept

    bad_kwarg = hyperparams.apply_overrides(hp, ["policy_kwargs.features_extractor_kwargs.neighbours=8"])
    assert hyperparams.invalid_keys("ppo", bad_kwarg) == ["policy_kwargs.features_extractor_kwargs.neighbours"]
    unknown = hyperparams.apply_overrides(hp, ["policy_kwargs.features_extractor_class=pointnet3"])
    with pytest.raises(ValueError, match=r"policy_kwargs\.features_extractor_class must be one of pointnet"):
        hyperparams.sb3_kwargs(unknown)
    from halffold.rl.train import TrainConfig, train

    with pytest.raises(ValueError, match=r"policy_kwargs\.features_extractor_class.*'pointnet3'"):
        train(
            TrainConfig(
                algo="ppo",
                steps=10,
                overrides=["policy_kwargs.features_extractor_class=pointnet3"],
                out="/nonexistent/never-written",
            )
        )


def test_flat_observations_are_refused() -> None:
    hp = dict(hyperparams.load("ppo"), batch_size=128, policy_kwargs={"features_extractor_class": "pointnet"})
    with pytest.raises(ValueError, match="particles observation"):
        build_model("ppo", hp, num_envs=1, seed=0, env_kwargs=dict(SMALL, obs_mode="particles_flat"))


def _train_argv(out: Path, *extra: str) -> list[str]:
    return [
        "rl",
        "train",
        "--algo",
        "ppo",
        "--steps",
        "256",
        "--envs",
        "2",
        "--out",
        str(out),
        "--env",
        json.dumps(SMALL),
        "--eval-every",
        "256",
        "--eval-episodes",
        "2",
        "--threads",
        "1",
        "--hp",
        "n_steps=64",
        "--hp",
        "batch_size=64",
        "--hp",
        "n_epochs=1",
        "--hp",
        "policy_kwargs.net_arch=[16,16]",
        "--hp",
        "policy_kwargs.features_extractor_class=pointnet",
        *extra,
    ]


def test_train_with_pointnet_writes_a_checkpoint_that_eval_loads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ppo-pointnet"
    extra = ["--hp", "policy_kwargs.features_extractor_kwargs=" + json.dumps(SMALL_NET)]
    assert main(_train_argv(out, *extra)) == 0
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 256
    config: dict[str, Any] = checkpoint.load_config(out)
    policy_kwargs = config["hyperparams"]["policy_kwargs"]
    assert policy_kwargs["features_extractor_class"] == "pointnet"
    assert policy_kwargs["features_extractor_kwargs"] == SMALL_NET

    policy, _ = checkpoint.load_policy(out)
    assert isinstance(policy.features_extractor, PointNetFeatures)
    assert policy.features_extractor.features_dim == 32

    assert main(["rl", "eval", "--checkpoint", str(out), "--episodes", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 2 and len(result["final_ious"]) == 2
    # the eval env is the training one and the policy is deterministic: the summary's score
    assert result["mean_final_iou"] == pytest.approx(summary["final_iou"], abs=1e-6)
