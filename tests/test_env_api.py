"""The Gymnasium face of HalfFold-v0: registration, spaces, checkers, info, rendering, kwargs."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import halffold
import numpy as np
import pytest
from conftest import SMALL, random_actions, toward_place
from halffold import ActionError, ConfigError, EpisodeOverError

INFO_KEYS = {"iou", "is_success", "gripper", "place", "hull_exit", "performance", "normalized_performance"}


def test_registered_without_time_limit() -> None:
    spec = gym.spec("HalfFold-v0")
    assert spec.max_episode_steps is None
    assert spec.vector_entry_point is not None
    env = gym.make("HalfFold-v0")
    assert isinstance(env.unwrapped, halffold.HalfFoldEnv)
    wrappers = []
    e = env
    while isinstance(e, gym.Wrapper):
        wrappers.append(type(e).__name__)
        e = e.env
    assert "TimeLimit" not in wrappers
    env.close()


def test_spaces() -> None:
    env = gym.make("HalfFold-v0")
    assert env.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert set(space.spaces) == {"points", "labels", "gripper", "place", "step"}
    p = env.unwrapped.num_particles
    assert p == 625
    assert space["points"].shape == (p, 3) and space["points"].dtype == np.float32
    assert space["labels"].shape == (p,) and space["labels"].dtype == np.int8
    assert space["gripper"].shape == (3,) and space["place"].shape == (3,)
    assert space["step"] == gym.spaces.Discrete(26)
    obs, _ = env.reset(seed=0)
    assert obs in space
    # The +y rows are upper, the rest (middle row included) bottom.
    labels = obs["labels"]
    assert set(np.unique(labels)) == {0, 1}
    upper_y = obs["points"][labels == 1, 1]
    assert (upper_y > 0).all()


def test_observations_stay_in_space_and_are_fresh() -> None:
    env = gym.make("HalfFold-v0", **SMALL)
    obs, _ = env.reset(seed=3)
    first = obs
    kept = {k: np.copy(v) for k, v in obs.items()}
    previous = obs
    for a in random_actions(0, 10):
        obs, reward, terminated, truncated, info = env.step(a)
        assert obs in env.observation_space
        assert isinstance(reward, float) and truncated is False
        assert obs["points"] is not previous["points"]
        assert not np.shares_memory(obs["points"], previous["points"])
        previous = obs
        if terminated:
            break
    for k, v in kept.items():  # the first observation was not overwritten
        assert np.array_equal(first[k], v)
    env.close()


def test_gymnasium_check_env() -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make("HalfFold-v0", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warnings either
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("obs_mode", ["particles", "particles_flat"])
def test_sb3_check_env(obs_mode: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    env = halffold.HalfFoldEnv(obs_mode=obs_mode, **SMALL)
    check_env(env, warn=True)


def test_flat_obs_matches_dict() -> None:
    d = halffold.HalfFoldEnv(**SMALL)
    f = halffold.HalfFoldEnv(obs_mode="particles_flat", **SMALL)
    od, _ = d.reset(seed=1)
    of, _ = f.reset(seed=1)
    p = d.num_particles
    assert f.observation_space.shape == (4 * p + 7,)
    assert of.dtype == np.float32 and of in f.observation_space
    s = f.flat_slices
    assert np.array_equal(of[s["points"]], od["points"].ravel())
    assert np.array_equal(of[s["labels"]], od["labels"].astype(np.float32))
    assert np.array_equal(of[s["gripper"]], od["gripper"])
    assert np.array_equal(of[s["place"]], od["place"])
    a = np.array([0.2, -0.9, 0.4], np.float32)
    od, *_ = d.step(a)
    of, *_ = f.step(a)
    assert of[s["step"]][0] == od["step"] == 1


def test_reward_is_iou_change_and_info_keys() -> None:
    env = gym.make("HalfFold-v0")
    obs, info = env.reset(seed=0)
    assert INFO_KEYS <= set(info)
    assert info["normalized_performance"] == 0.0
    iou0 = info["iou"]
    total, prev = 0.0, iou0
    terminated = False
    steps = 0
    while not terminated:
        obs, reward, terminated, truncated, info = env.step(toward_place(obs))
        steps += 1
        assert INFO_KEYS <= set(info)
        assert reward == pytest.approx(info["iou"] - prev, abs=1e-6)
        assert info["performance"] == info["iou"]
        assert np.allclose(info["gripper"], obs["gripper"]) and np.allclose(info["place"], obs["place"])
        assert isinstance(info["hull_exit"], bool)
        total += reward
        prev = info["iou"]
        if not terminated:
            assert "final_iou" not in info and info["is_success"] is False
    assert "final_iou" in info and info["final_iou"] == pytest.approx(info["iou"], abs=1e-6)
    assert total == pytest.approx(info["final_iou"] - iou0, abs=1e-5)
    assert info["is_success"] == (info["final_iou"] >= 0.8)
    assert steps < 25  # reached the place
    env.close()


def test_action_scaling_and_norm_cap() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    obs, _ = env.reset(seed=0)
    g0 = obs["gripper"].astype(np.float64)
    obs, *_ = env.step(np.array([0.0, -0.5, 0.0], np.float32))  # 0.5 v = 1.5 cm
    assert np.allclose(obs["gripper"] - g0, [0, -0.015, 0], atol=1e-6)
    g0 = obs["gripper"].astype(np.float64)
    obs, *_ = env.step(np.array([1.0, -1.0, 1.0], np.float32))  # norm capped at v
    assert np.linalg.norm(obs["gripper"] - g0) == pytest.approx(0.03, abs=1e-6)


def test_hull_exit() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    env.reset(seed=0)
    info = {}
    for _ in range(3):  # move away from the cloth, -x
        _, _, _, _, info = env.step(np.array([-1.0, 0.0, 0.0], np.float32))
    assert info["hull_exit"] is True


def test_max_steps_terminates() -> None:
    env = gym.make("HalfFold-v0", max_steps=3, **SMALL)
    assert env.observation_space["step"] == gym.spaces.Discrete(4)
    env.reset(seed=0)
    done = [env.step(np.array([0, 0, 1], np.float32))[2] for _ in range(3)]
    assert done == [False, False, True]
    with pytest.raises(EpisodeOverError):
        env.unwrapped.step(np.zeros(3, np.float32))


def test_step_after_termination_raises() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    obs, _ = env.reset(seed=0)
    terminated = False
    while not terminated:
        obs, _, terminated, _, _ = env.step(toward_place(obs))
    with pytest.raises(EpisodeOverError) as excinfo:
        env.step(np.zeros(3, np.float32))
    assert isinstance(excinfo.value, RuntimeError)
    assert "reset" in str(excinfo.value)
    env.reset()
    env.step(np.zeros(3, np.float32))  # fine again


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_actions_raise(bad: float) -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    env.reset(seed=0)
    before = env.core.positions()
    with pytest.raises(ActionError) as excinfo:
        env.step(np.array([0.0, bad, 0.0], np.float32))
    assert isinstance(excinfo.value, ValueError)
    assert excinfo.value.index == 1
    assert np.array_equal(env.core.positions(), before)  # nothing moved
    env.step(np.zeros(3, np.float32))


@pytest.mark.parametrize("action", [np.zeros(2), np.zeros((1, 3)), np.zeros(4)])
def test_bad_action_shape_raises(action: np.ndarray) -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    env.reset(seed=0)
    with pytest.raises(ActionError, match="shape"):
        env.step(action)


def test_render_rgb_array() -> None:
    env = gym.make("HalfFold-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    h, w, _ = frame.shape
    assert w > h  # top and side view side by side
    colours = {tuple(c) for c in frame.reshape(-1, 3)[::7]}
    from halffold.render import BOTTOM, GRIPPER, PLACE, UPPER

    for c in (UPPER, BOTTOM, GRIPPER, PLACE):
        assert c in colours
    env.step(np.array([0, -1, 1], np.float32))
    assert not np.array_equal(env.render(), frame)
    with pytest.warns(UserWarning, match="render_mode"):
        assert halffold.HalfFoldEnv(**SMALL).render() is None


# -- kwargs -------------------------------------------------------------------------------------


def _lifted(**kwargs: Any) -> tuple[float, np.ndarray]:
    """The largest spring stretch and the particles after the same 4 lifting moves."""
    env = halffold.HalfFoldEnv(**kwargs)
    env.reset(seed=0)
    for _ in range(4):
        _, _, _, _, info = env.step(np.array([0.0, -0.5, 1.0], np.float32))
    return info["max_stretch"], env.core.positions()


def test_cloth_kwargs_change_the_env() -> None:
    env = halffold.HalfFoldEnv(cloth={"width": 0.3, "height": 0.2, "resolution": 13})
    assert env.num_particles == 13 * 9
    assert env.observation_space["points"].shape == (13 * 9, 3)
    obs, _ = env.reset(seed=0)
    extent = obs["points"].max(axis=0) - obs["points"].min(axis=0)
    assert extent[:2] == pytest.approx([0.3, 0.2], abs=0.005)  # the cloth is 0.3 x 0.2 m
    assert len(np.unique(np.round(obs["points"][:, 0], 3))) == 13  # 13 columns of particles
    # The physical fields act: the same moves stretch a stiffer cloth less and a heavier one more,
    # and a softer bending gives another shape.
    cloth = {"resolution": 9}
    stretch, points = _lifted(cloth=cloth)
    stiff, _ = _lifted(cloth={**cloth, "elastic": 80})
    heavy, _ = _lifted(cloth={**cloth, "mass": 0.2})
    _, soft = _lifted(cloth={**cloth, "bending": 25.0})
    assert stiff < stretch < heavy
    assert np.abs(soft - points).max() > 1e-3


def test_randomize_draws_from_the_seed() -> None:
    env = halffold.HalfFoldEnv(randomize=True, **SMALL)
    draws = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        draws.append((info["cloth"]["elastic"], info["cloth"]["bending"]))
    assert all(20 <= e <= 100 and 20 <= b <= 100 for e, b in draws)
    assert len(set(draws)) == 6
    _, info = env.reset(seed=2)
    assert (info["cloth"]["elastic"], info["cloth"]["bending"]) == draws[2]
    fixed = halffold.HalfFoldEnv(**SMALL)
    assert {fixed.reset(seed=s)[1]["cloth"]["elastic"] for s in range(3)} == {40.0}


def test_preset_and_config_kwargs() -> None:
    # The reference preset's 0.5 kg cloth stretches far more under the same moves than the default's.
    assert _lifted(preset="reference", **SMALL)[0] > 1.2 * _lifted(**SMALL)[0]
    # A wider place tolerance ends the episode as soon as the gripper is within it: straight toward
    # the place the gripper is 5.3 cm away after 5 steps and 2.8 cm after 6.
    steps = []
    for tolerance in (0.03, 0.06):
        env = halffold.HalfFoldEnv(config={"task": {"place_tolerance": tolerance}}, **SMALL)
        obs, _ = env.reset(seed=0)
        terminated = False
        while not terminated:
            obs, _, terminated, _, info = env.step(toward_place(obs))
            distance = float(np.linalg.norm(obs["gripper"] - obs["place"]))
            assert terminated == (distance <= tolerance + 1e-6)
        steps.append(int(obs["step"]))
    assert steps == [6, 5]
    env = halffold.HalfFoldEnv(config={"jitter": {"translation": 0.01}}, **SMALL)
    a, _ = env.reset(seed=0)
    b, _ = env.reset(seed=1)
    assert not np.array_equal(a["points"], b["points"])  # jitter follows the seed


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"cloth": {"elastic": -1.0}}, "cloth.elastic"),
        ({"cloth": {"bending": float("nan")}}, "cloth.bending"),
        ({"cloth": {"resolution": 1}}, "cloth.resolution"),
        ({"cloth": {"width": 0.0}}, "cloth.width"),
        ({"cloth": {"mass": 1e9}}, "cloth.mass"),
        ({"cloth": {"elastik": 3}}, "elastik"),
        ({"cloth": [1, 2]}, "cloth"),
        ({"randomize": "yes"}, "randomize"),
        ({"randomize": 1}, "randomize"),
        ({"obs_mode": "pixels"}, "obs_mode"),
        ({"render_mode": "depth_array"}, "render_mode"),
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": 2.5}, "max_steps"),
        ({"max_steps": 100000}, "max_steps"),
        ({"max_steps": True}, "max_steps"),
        ({"preset": "fancy"}, "preset"),
        ({"config": {"sim": {"dt": -1.0}}}, "sim.dt"),
        ({"config": {"simulator": {}}}, "simulator"),
        ({"config": {"task": {"pick": [2.0, 0.0]}}}, "task.pick"),
        ({"config": "nope"}, "config"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*render_mode")
def test_bad_kwargs_raise_value_error_naming_them(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name.replace(".", r"\.")) as excinfo:
        gym.make("HalfFold-v0", **kwargs)
    assert isinstance(excinfo.value, halffold.HalfFoldError)


def test_unknown_kwarg_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        gym.make("HalfFold-v0", elastic=40)


# -- reset options --------------------------------------------------------------------------------


def test_reset_options_override_one_episode() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    base, info = env.reset(seed=0)
    assert info["cloth"]["elastic"] == 40
    turned, info = env.reset(seed=0, options={"cloth": {"elastic": 90, "bending": 30}, "pose": {"rotation": 30}})
    assert info["cloth"]["elastic"] == 90 and info["cloth"]["bending"] == 30
    assert not np.allclose(turned["points"], base["points"])
    # The cloth is the same shape, rotated about its centre.
    assert np.allclose(
        np.linalg.norm(turned["points"][:, :2], axis=1), np.linalg.norm(base["points"][:, :2], axis=1), atol=5e-3
    )
    again, info = env.reset(seed=0)
    assert info["cloth"]["elastic"] == 40
    assert np.array_equal(again["points"], base["points"])
    moved, _ = env.reset(seed=0, options={"pose": {"translation": [0.05, 0.0]}})
    assert np.allclose(moved["points"][:, 0] - base["points"][:, 0], 0.05, atol=1e-5)


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"cloth": {"width": 0.3}}, "width"),
        ({"cloth": {"resolution": 30}}, "resolution"),
        ({"cloth": {"polygon": [[0, 0], [1, 0], [0, 1]]}}, "polygon"),
        ({"cloth": {"elastic": -5}}, "cloth.elastic"),
        ({"cloth": {"elastic": float("nan")}}, "cloth.elastic"),
        ({"cloth": {"stiffness": 5}}, "stiffness"),
        ({"pose": {"rotation": 400}}, "pose.rotation"),
        ({"pose": {"spin": 1}}, "spin"),
        ({"pose": {"translation": [1]}}, "translation"),
        ({"cloths": {}}, "cloths"),
        ("elastic=4", "options"),
    ],
)
def test_bad_reset_options_raise(options: object, name: str) -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    with pytest.raises(ValueError, match=name) as excinfo:
        env.reset(seed=0, options=options)  # type: ignore[arg-type]
    assert isinstance(excinfo.value, ConfigError)


def test_geometry_at_reset_is_a_clear_error() -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    with pytest.raises(ConfigError, match="geometry") as excinfo:
        env.reset(options={"cloth": {"height": 0.3}})
    assert "gymnasium.make" in str(excinfo.value)


@pytest.mark.parametrize("seed", [-1, 2**64, 1.5, "7"])
def test_bad_seeds_raise(seed: object) -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)  # type: ignore[arg-type]


def test_gil_released_during_physics() -> None:
    """While one thread is inside a long native rollout, another Python thread keeps running: with
    the GIL held, no Python bytecode could run between the call's start and end."""
    import threading
    import time

    env = halffold.HalfFoldEnv()
    env.reset(seed=0)
    actions = np.tile(np.array([0.0, 0.0, 1.0], np.float32), (25, 1))
    window: list[float] = []

    def run() -> None:
        window.append(time.perf_counter())
        env.rollout(actions)
        window.append(time.perf_counter())

    worker = threading.Thread(target=run)
    ticks: list[float] = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = window
    inside = [t for t in ticks if start + 0.002 < t < end - 0.002]
    assert end - start > 0.02 and len(inside) > 100, (end - start, len(inside))


def test_flat_layout_is_the_simulators() -> None:
    env = halffold.HalfFoldEnv(obs_mode="particles_flat", **SMALL)
    p = env.num_particles
    assert [(k, s.stop - s.start) for k, s in env.flat_slices.items()] == halffold._core.flat_layout(p)
    assert env.observation_space.shape == (4 * p + 7,)


def test_rollout_runs_in_the_simulator_and_stops_at_the_end() -> None:
    env = halffold.HalfFoldEnv(max_steps=3, **SMALL)
    env.reset(seed=0)
    r = env.rollout(np.zeros((5, 3), np.float32))
    assert len(r.rewards) == len(r.iou) == 3 and r.terminated and r.final_iou == pytest.approx(float(r.iou[-1]))
    env.reset(seed=0)
    bad = np.zeros((2, 3), np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ActionError) as excinfo:
        env.rollout(bad)
    assert excinfo.value.index == 0 and env.core.step_index == 1  # the step before it stays taken
