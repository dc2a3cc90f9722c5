"""Same seed, same episode: bit-identical replays, state snapshots and pickling."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium as gym
import halffold
import numpy as np
import pytest
from conftest import SMALL, assert_same, random_actions
from halffold import SnapshotError


def rollout(env: Any, seed: int | None, actions: list[np.ndarray], options: dict | None = None) -> list[Any]:
    """Everything an episode returns: observations, rewards, flags and the scalar infos."""
    obs, info = env.reset(seed=seed, options=options)
    out: list[Any] = [obs, info["iou"]]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out += [obs, reward, terminated, truncated, info["iou"], info["hull_exit"], info.get("final_iou")]
        if terminated:
            break
    return out


def assert_same_rollout(a: list[Any], b: list[Any]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, (dict, np.ndarray)):
            assert_same(x, y)
        else:
            assert x == y


@pytest.mark.parametrize("randomize", [False, True])
def test_same_seed_same_episode(randomize: bool) -> None:
    actions = random_actions(1, 25)
    a = rollout(gym.make("HalfFold-v0", randomize=randomize), 11, actions)
    b = rollout(gym.make("HalfFold-v0", randomize=randomize), 11, actions)
    assert_same_rollout(a, b)
    # The compared episode ran to its end, so the release, settling and score were compared too:
    # the last step terminated (a[-5]) and carried the final IoU (a[-1]).
    assert a[-5] is True and isinstance(a[-1], float)
    if randomize:  # another seed draws another cloth, so the comparison above is not vacuous
        other = rollout(gym.make("HalfFold-v0", randomize=True), 12, actions)
        with pytest.raises(AssertionError):
            assert_same_rollout(a, other)


def test_reset_without_seed_continues_the_stream() -> None:
    env = halffold.HalfFoldEnv(randomize=True, **SMALL)
    env.reset(seed=5)
    second = [env.reset()[1]["cloth"]["elastic"] for _ in range(3)]
    env.reset(seed=5)
    again = [env.reset()[1]["cloth"]["elastic"] for _ in range(3)]
    assert second == again
    assert len(set(second)) == 3


def test_get_set_state_continues_bit_identically() -> None:
    env = halffold.HalfFoldEnv(randomize=True)
    actions = random_actions(2, 12)
    env.reset(seed=4)
    for a in actions[:4]:
        env.step(a)
    state = env.get_state()
    first = [env.step(a) for a in actions[4:]]
    env.reset(seed=99)  # somewhere else entirely
    env.step(actions[0])
    env.set_state(pickle.loads(pickle.dumps(state)))
    second = [env.step(a) for a in actions[4:]]
    for x, y in zip(first, second):
        assert_same(x[0], y[0])
        assert x[1:4] == y[1:4]
        assert x[4]["iou"] == y[4]["iou"] and x[4]["normalized_performance"] == y[4]["normalized_performance"]
    # The seed stream is part of the state: the next seedless reset matches too.
    env.set_state(state)
    a, _ = env.reset()
    env.set_state(state)
    b, _ = env.reset()
    assert_same(a, b)


def test_state_of_another_cloth_is_rejected() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    other = halffold.HalfFoldEnv(cloth={"resolution": 11})
    with pytest.raises(SnapshotError) as excinfo:
        env.set_state(other.get_state())
    assert isinstance(excinfo.value, ValueError)
    with pytest.raises(SnapshotError, match="another config"):
        env.set_state(halffold.HalfFoldEnv(config={"task": {"max_steps": 9}}, **SMALL).get_state())
    with pytest.raises(SnapshotError):
        env.core.restore(b"not a snapshot")
    with pytest.raises(SnapshotError):  # the core checks the particle count itself
        env.core.restore(other.core.snapshot())


@pytest.mark.parametrize("wrapped", [False, True])
def test_env_pickles_mid_episode(wrapped: bool) -> None:
    env: Any = gym.make("HalfFold-v0", randomize=True, **SMALL)
    if not wrapped:
        env = env.unwrapped
    actions = random_actions(3, 10)
    env.reset(seed=8)
    for a in actions[:3]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    deep = copy.deepcopy(env)
    for a in actions[3:]:
        x = env.step(a)
        for other in (clone, deep):
            y = other.step(a)
            assert_same(x[0], y[0])
            assert x[1:4] == y[1:4]
        if x[2]:
            break
    # The Python RNG travels too.
    assert env.unwrapped.np_random.integers(1 << 30) == clone.unwrapped.np_random.integers(1 << 30)


def test_core_env_pickles() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    env.reset(seed=1)
    env.step(np.array([0, -1, 1], np.float32))
    core = pickle.loads(pickle.dumps(env.core))
    assert np.array_equal(core.positions(), env.core.positions())
    assert core.step_index == 1 and core.config_json == env.core.config_json


def test_seedless_first_resets_draw_distinct_episodes() -> None:
    """Gymnasium's convention: without a seed, the first reset seeds from entropy, so envs differ
    (native batch, Gymnasium's own vector envs, SB3's adapter, fresh single envs)."""
    import halffold.sb3

    kwargs = {"randomize": True, **SMALL}

    def distinct(values: Any) -> bool:
        values = [float(v) for v in values]
        return len(set(values)) == len(values)

    native = gym.make_vec("HalfFold-v0", num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    assert distinct(native.reset()[1]["cloth"]["elastic"])
    assert distinct(native.reset()[1]["cloth"]["elastic"])  # and the streams go on apart
    sync = gym.make_vec("HalfFold-v0", num_envs=3, vectorization_mode="sync", **kwargs)
    assert distinct(sync.reset()[1]["cloth"]["elastic"])
    sb3 = halffold.sb3.make_vec_env(3, monitor=False, **kwargs)
    sb3.reset()
    assert distinct(info["cloth"]["elastic"] for info in sb3.reset_infos)
    fresh = [halffold.HalfFoldEnv(**kwargs).reset()[1]["cloth"]["elastic"] for _ in range(3)]
    assert distinct(fresh)
    # A seed still makes them equal, bit for bit.
    a, _ = halffold.HalfFoldEnv(**kwargs).reset(seed=3)
    b, _ = halffold.HalfFoldEnv(**kwargs).reset(seed=3)
    assert_same(a, b)
