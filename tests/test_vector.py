"""The native vector env (Gymnasium, NEXT_STEP autoreset) and the Stable-Baselines3 adapter."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import halffold
import numpy as np
import pytest
from conftest import SMALL, assert_same
from halffold import ActionError, ConfigError, HalfFoldVectorEnv

#: Short episodes, so that a few dozen steps cross several autoresets.
SHORT: dict[str, Any] = {**SMALL, "max_steps": 4}


def make_vec(n: int, **kwargs: Any) -> Any:
    return gym.make_vec("HalfFold-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def test_make_vec_returns_the_native_batch() -> None:
    envs = make_vec(3, **SMALL)
    assert isinstance(envs, HalfFoldVectorEnv) and isinstance(envs, gym.vector.VectorEnv)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    single = gym.make("HalfFold-v0", **SMALL)
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, 3)
    assert envs.action_space == gym.vector.utils.batch_space(single.action_space, 3)
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space
    assert obs["points"].shape == (3, single.unwrapped.num_particles, 3)
    # The default mode for this id is the native one.
    assert isinstance(gym.make_vec("HalfFold-v0", num_envs=2, **SMALL), HalfFoldVectorEnv)


@pytest.mark.parametrize("obs_mode", ["particles", "particles_flat"])
def test_env_i_equals_a_single_env_step_for_step(obs_mode: str) -> None:
    n, steps, seed = 3, 14, 21
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, n, 3)).astype(np.float32)
    envs = make_vec(n, obs_mode=obs_mode, randomize=True, **SHORT)
    singles = [gym.make("HalfFold-v0", obs_mode=obs_mode, randomize=True, **SHORT) for _ in range(n)]
    obs, info = envs.reset(seed=seed)
    ended = [False] * n
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=seed + i)
        assert_same(_index(obs, i), o)
        assert info["iou"][i] == np.float32(inf["iou"])
    resets = 0
    for t in range(steps):
        obs, reward, terminated, truncated, info = envs.step(actions[t])
        assert obs in envs.observation_space
        assert not truncated.any()
        for i, env in enumerate(singles):
            if ended[i]:  # NEXT_STEP: this call reset env i
                o, inf = env.reset()
                r, term = 0.0, False
                resets += 1
            else:
                o, r, term, _, inf = env.step(actions[t, i])
            assert_same(_index(obs, i), o)
            assert reward[i] == np.float32(r) and terminated[i] == term
            assert info["iou"][i] == np.float32(inf["iou"])
            assert info["hull_exit"][i] == inf["hull_exit"]
            assert info["normalized_performance"][i] == pytest.approx(inf["normalized_performance"], abs=1e-5)
            if term:
                assert info["_final_iou"][i] and info["final_iou"][i] == np.float32(inf["final_iou"])
            ended[i] = term
    assert resets >= n  # crossed autoresets


def test_seeds_list_and_determinism() -> None:
    a = make_vec(2, randomize=True, **SMALL)
    b = make_vec(2, randomize=True, **SMALL)
    oa, ia = a.reset(seed=[7, 3])
    ob, ib = b.reset(seed=7)
    assert_same(_index(oa, 0), _index(ob, 0))
    assert (
        ia["cloth"]["elastic"][0] == ib["cloth"]["elastic"][0]
        and ia["cloth"]["elastic"][1] != ib["cloth"]["elastic"][1]
    )
    single = halffold.HalfFoldEnv(randomize=True, **SMALL)
    assert single.reset(seed=3)[1]["cloth"]["elastic"] == pytest.approx(ia["cloth"]["elastic"][1])
    # Same seed, same batch rollout.
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 1, size=(8, 2, 3)).astype(np.float32)
    a.reset(seed=5)
    b.reset(seed=5)
    for act in acts:
        xa, xb = a.step(act), b.step(act)
        assert_same(xa[0], xb[0])
        assert np.array_equal(xa[1], xb[1]) and np.array_equal(xa[2], xb[2])


_THREADS_SCRIPT = """
import hashlib, sys
import numpy as np
import gymnasium as gym
import halffold
envs = gym.make_vec("HalfFold-v0", num_envs=4, vectorization_mode="vector_entry_point", randomize=True,
                    cloth={"resolution": 9}, max_steps=4)
obs, _ = envs.reset(seed=3)
h = hashlib.sha256(obs["points"].tobytes())
rng = np.random.default_rng(0)
for _ in range(10):
    obs, r, term, _, _ = envs.step(rng.uniform(-1, 1, (4, 3)).astype(np.float32))
    h.update(obs["points"].tobytes()); h.update(r.tobytes()); h.update(term.tobytes())
print(h.hexdigest())
"""


def test_results_do_not_depend_on_the_thread_count() -> None:
    import os
    import subprocess
    import sys

    digests = set()
    for threads in ("1", "3"):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        out = subprocess.run(
            [sys.executable, "-c", _THREADS_SCRIPT], env=env, capture_output=True, text=True, check=True
        )
        digests.add(out.stdout.strip())
    assert len(digests) == 1


def test_reset_mask_resets_only_those_envs() -> None:
    # Randomised cloths and a jittered pose, so each reset of a seed stream starts a different episode.
    kwargs: dict[str, Any] = {**SMALL, "randomize": True, "config": {"jitter": {"translation": 0.01, "rotation": 5.0}}}
    envs = make_vec(3, **kwargs)
    obs0, _ = envs.reset(seed=0)
    moved, *_ = envs.step(np.tile([0.0, -1.0, 1.0], (3, 1)).astype(np.float32))
    obs, info = envs.reset(options={"reset_mask": np.array([True, False, True])})
    # Envs 0 and 2 continued their own seed streams: their second episode is a single env's
    # seedless reset after reset(seed=0 + i), and differs from their first.
    for i in (0, 2):
        single = halffold.HalfFoldEnv(**kwargs)
        first, _ = single.reset(seed=i)
        assert_same(first, _index(obs0, i))
        second, _ = single.reset()
        assert_same(_index(obs, i), second)
        assert not np.array_equal(_index(obs, i)["points"], _index(obs0, i)["points"])
    assert_same(_index(obs, 1), _index(moved, 1))
    assert obs["step"].tolist() == [0, 1, 0]
    with pytest.raises(ConfigError, match="reset_mask"):
        envs.reset(options={"reset_mask": [True]})


def test_reset_options_apply_to_every_env() -> None:
    envs = make_vec(2, **SMALL)
    _, info = envs.reset(seed=0, options={"cloth": {"elastic": 77.0}})
    assert info["cloth"]["elastic"].tolist() == [77.0, 77.0]
    with pytest.raises(ConfigError, match="geometry"):
        envs.reset(options={"cloth": {"resolution": 5}})


def test_bad_actions_leave_the_batch_untouched() -> None:
    envs = make_vec(2, **SMALL)
    obs, _ = envs.reset(seed=0)
    bad = np.zeros((2, 3), np.float32)
    bad[1, 2] = np.nan
    with pytest.raises(ActionError, match="env 1") as excinfo:
        envs.step(bad)
    assert isinstance(excinfo.value, ValueError) and excinfo.value.index == 2
    with pytest.raises(ActionError, match="shape"):
        envs.step(np.zeros((3, 3), np.float32))
    again, *_ = envs.step(np.zeros((2, 3), np.float32))
    assert again["step"].tolist() == [1, 1]


@pytest.mark.parametrize(
    ("kwargs", "name"), [({"num_envs": 0}, "num_envs"), ({"num_envs": 2, "obs_mode": "x"}, "obs_mode")]
)
def test_bad_vector_kwargs(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        HalfFoldVectorEnv(**kwargs)
    with pytest.raises(ValueError, match="seed"):
        HalfFoldVectorEnv(num_envs=2, **SMALL).reset(seed=[1, 2, 3])


def test_vector_render() -> None:
    from halffold.render import BOTTOM, GRIPPER, UPPER

    envs = make_vec(2, render_mode="rgb_array", **SMALL)
    envs.reset(seed=0)
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    for frame in frames:
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        assert frame.min() < frame.max()  # not a blank image
        colours = {tuple(c) for c in frame.reshape(-1, 3)}
        assert {UPPER, BOTTOM, GRIPPER} <= colours  # the cloth's two halves and the gripper are drawn
    actions = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, 1.0]], np.float32)
    envs.step(actions)
    after = envs.render()
    # Each frame is its own env's: the one a single env with its seed draws after the same action.
    for i in range(2):
        assert not np.array_equal(after[i], frames[i])
        single = halffold.HalfFoldEnv(render_mode="rgb_array", **SMALL)
        single.reset(seed=i)
        single.step(actions[i])
        assert np.array_equal(after[i], single.render())
    assert not np.array_equal(after[0], after[1])


# -- Stable-Baselines3 ----------------------------------------------------------------------------


def test_sb3_adapter_conventions() -> None:
    from halffold.sb3 import HalfFoldSB3VecEnv, make_vec_env
    from stable_baselines3.common.vec_env import VecEnv

    venv = make_vec_env(2, seed=4, monitor=False, **SHORT)
    assert isinstance(venv, HalfFoldSB3VecEnv) and isinstance(venv, VecEnv)
    obs = venv.reset()
    single = halffold.HalfFoldEnv(**SHORT)
    o, _ = single.reset(seed=5)  # env 1 got seed 4 + 1
    assert_same({k: v[1] for k, v in obs.items()}, o)
    zero = np.zeros((2, 3), np.float32)
    done_seen = False
    for _ in range(6):
        obs, rewards, dones, infos = venv.step(zero)
        assert rewards.dtype == np.float32 and dones.dtype == bool and len(infos) == 2
        for i in range(2):
            assert infos[i]["TimeLimit.truncated"] is False
            assert "iou" in infos[i] and "hull_exit" in infos[i]
        if dones.any():
            done_seen = True
            i = int(np.flatnonzero(dones)[0])
            term = infos[i]["terminal_observation"]
            assert term["step"] == 4 and obs["step"][i] == 0  # reset at once
            assert "final_iou" in infos[i]
    assert done_seen


def test_sb3_ppo_trains_on_the_native_batch(tmp_path: Any) -> None:
    from halffold.sb3 import make_vec_env
    from stable_baselines3 import PPO

    venv = make_vec_env(4, seed=0)  # the default cloth: 625 particles
    model = PPO(
        "MultiInputPolicy",
        venv,
        n_steps=64,
        batch_size=64,
        n_epochs=2,
        policy_kwargs={"net_arch": [32]},
        seed=0,
        verbose=0,
    )
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    model.learn(total_timesteps=2_000)
    # Whole rollouts of 4 envs x 64 steps until 2,000 are reached: 8 rollouts, 2,048 steps.
    assert model.num_timesteps == 8 * 4 * 64
    assert model._n_updates == 8 * 2  # each rollout trained for n_epochs = 2
    after = model.policy.state_dict()
    changed = [k for k in before if not np.array_equal(before[k].cpu().numpy(), after[k].cpu().numpy())]
    assert any("action_net" in k for k in changed) and any("value_net" in k for k in changed), changed
    # VecMonitor logged whole episodes (the task's 25 steps at most) with their final IoU.
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 4 * (512 // 25)
    assert all(1 <= e["l"] <= 25 and 0.0 <= e["final_iou"] <= 1.0 for e in episodes)
    flat = make_vec_env(2, obs_mode="particles_flat", **SMALL)
    PPO("MlpPolicy", flat, n_steps=32, batch_size=32, n_epochs=1, policy_kwargs={"net_arch": [16]}, verbose=0).learn(64)


def _index(obs: Any, i: int) -> Any:
    if isinstance(obs, dict):
        return {k: v[i] for k, v in obs.items()}
    return obs[i]
