"""Every observation an env emits, under any config it accepts, lies in its observation space;
configs whose gripper could not be where an episode starts are refused, naming the field."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import halffold
import numpy as np
import pytest
from conftest import env_makers, random_actions

SMALL_CLOTH = {"resolution": 7}


def run_in_space(env: gym.Env[Any, Any], seed: int, steps: int = 8, options: dict[str, Any] | None = None) -> int:
    """Resets and steps `env` with random actions, checking each observation; returns the steps."""
    obs, _ = env.reset(seed=seed, options=options)
    assert env.observation_space.contains(obs), "reset"
    n = 0
    for a in random_actions(seed, steps):
        obs, _, terminated, _, _ = env.step(a)
        n += 1
        assert env.observation_space.contains(obs), f"step {n}"
        if terminated:
            break
    return n


@pytest.mark.parametrize(
    "kwargs",
    [
        {"config": {"pose": {"translation": [0.2, 0.0]}}},
        {"config": {"pose": {"translation": [-0.15, -0.15], "rotation": 180.0}}},
        {"config": {"pose": {"rotation": -180.0}, "jitter": {"translation": 0.05, "rotation": 30.0}}},
        {"config": {"task": {"workspace": [[-0.12, 0.12], [-0.12, 0.12], [0.0, 0.05]]}}},
        {"config": {"task": {"min_gripper_z": 0.012, "lift": 0.25}}},
        {"config": {"task": {"lift": 0.0, "min_gripper_z": 0.0}}},
        {"cloth": {"width": 0.05, "height": 0.4, "resolution": 3}},
        {"cloth": {"width": 0.4, "height": 0.4, "resolution": 9}},
        {"config": {"randomize": {"enabled": True, "rotation": 180.0}}, "cloth": SMALL_CLOTH},
        {"obs_mode": "particles_flat", "config": {"pose": {"translation": [0.15, 0.15]}}},
        {"obs_mode": "camera", "config": {"pose": {"translation": [0.1, -0.1]}}},
    ],
)
def test_observations_stay_in_their_space_at_the_extremes(kwargs: dict[str, Any]) -> None:
    kwargs = {"cloth": SMALL_CLOTH, **kwargs}
    env = gym.make("HalfFold-v0", **kwargs).unwrapped
    for seed in range(3):
        assert run_in_space(env, seed) >= 1


def test_reset_options_at_the_extremes_stay_in_the_space() -> None:
    env = halffold.HalfFoldEnv(cloth=SMALL_CLOTH)
    for pose in ({"translation": [0.18, -0.18], "rotation": 180.0}, {"translation": [-0.18, 0.18], "rotation": -90.0}):
        run_in_space(env, 0, options={"pose": pose})


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"config": {"pose": {"translation": [0.5, 0.0]}}}, "pose.translation"),
        ({"config": {"pose": {"translation": [0.0, -0.3]}}}, "pose.translation"),
        ({"config": {"task": {"workspace": [[-0.05, 0.05], [-0.3, 0.3], [0.0, 0.3]]}}}, "pose.translation"),
        ({"config": {"task": {"min_gripper_z": 0.5}}}, "task.min_gripper_z"),
        ({"config": {"task": {"lift": 0.2, "workspace": [[-0.3, 0.3], [-0.3, 0.3], [0.0, 0.1]]}}}, "task.lift"),
    ],
)
def test_unreachable_starts_are_refused_naming_the_field(kwargs: dict[str, Any], field: str) -> None:
    for make in env_makers(**kwargs):
        with pytest.raises(halffold.ConfigError) as excinfo:
            make()
        assert excinfo.value.field == field, excinfo.value


def test_a_reset_pose_out_of_reach_is_refused() -> None:
    env = halffold.HalfFoldEnv(cloth=SMALL_CLOTH)
    with pytest.raises(halffold.ConfigError) as excinfo:
        env.reset(seed=0, options={"pose": {"translation": [0.5, 0.0]}})
    assert excinfo.value.field == "options.pose.translation"
    obs, _ = env.reset(seed=0)  # the env is still usable
    assert env.observation_space.contains(obs)


# -- one info schema --------------------------------------------------------------------------


@pytest.mark.parametrize("obs_mode", ["particles", "camera"])
def test_vector_infos_have_the_single_envs_keys(obs_mode: str) -> None:
    kwargs: dict[str, Any] = {"cloth": SMALL_CLOTH, "max_steps": 2, "obs_mode": obs_mode}
    single = halffold.HalfFoldEnv(**kwargs)
    vec = gym.make_vec("HalfFold-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    _, info = single.reset(seed=0)
    _, vinfo = vec.reset(seed=0)

    def keys(vector_info: dict[str, Any]) -> set[str]:
        return {k for k in vector_info if not k.startswith("_")}

    assert keys(vinfo) == set(info)
    assert set(info["cloth"]) == keys(vinfo["cloth"])
    assert vinfo["cloth"]["elastic"][0] == info["cloth"]["elastic"]
    assert "max_stretch" in info
    zero = np.zeros(3, np.float32)
    for _ in range(2):  # the last step adds final_iou to both
        _, _, terminated, _, info = single.step(zero)
        _, _, vterminated, _, vinfo = vec.step(np.zeros((2, 3), np.float32))
        assert keys(vinfo) == set(info)
        assert vinfo["iou"][0] == info["iou"] and vinfo["max_stretch"][0] == info["max_stretch"]
    assert terminated and vterminated.all() and vinfo["final_iou"][0] == info["final_iou"]
