"""Camera observation modes: ``obs_mode="camera" | "camera_nolabel" | "rgbd"`` and ``perception=``.

Episodes are short (a Triangular fold is 8 steps; ``max_steps`` caps the rest), so the whole file
runs in a few seconds.
"""

from __future__ import annotations

import pickle
import warnings
from typing import Any

import gymnasium as gym
import halffold
import numpy as np
import pytest
from conftest import assert_same, env_makers, random_actions
from halffold.baselines import Triangular

MODES = ["camera", "camera_nolabel", "rgbd"]
#: A short episode (the step limit ends it).
SHORT: dict[str, Any] = {"max_steps": 4}
#: Camera noise, so that determinism is tested on a drawn stream (depth and label noise).
NOISY: dict[str, Any] = {"depth_noise_std": 0.002, "label_noise": {"boundary_distance": 0.02, "flip_probability": 0.3}}


def make(mode: str, **kwargs: Any) -> halffold.HalfFoldEnv:
    env = gym.make("HalfFold-v0", obs_mode=mode, **kwargs).unwrapped
    assert isinstance(env, halffold.HalfFoldEnv)
    return env


def episode(env: halffold.HalfFoldEnv, seed: int, actions: list[np.ndarray]) -> list[Any]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, _, terminated, _, _ = env.step(a)
        out.append(obs)
        if terminated:
            break
    return out


@pytest.mark.parametrize("mode", MODES)
def test_check_env_passes(mode: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = make(mode, render_mode="rgb_array", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


@pytest.mark.parametrize("mode", MODES)
def test_observations_have_fixed_shapes_within_the_space(mode: str) -> None:
    env = make(mode, perception={"max_points": 300}, **SHORT)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    obs, info = env.reset(seed=3)
    steps = [obs]
    terminated = False
    while not terminated:
        obs, _, terminated, _, info = env.step(np.array([0.3, -1.0, 0.4], np.float32))
        steps.append(obs)
        assert isinstance(info["estimated_iou"], float) and 0.0 <= info["estimated_iou"] <= 1.0
        assert isinstance(info["points_dropped"], int) and info["points_dropped"] >= 0
    for o in steps:
        assert o.keys() == space.spaces.keys()
        assert o in space
    if mode == "rgbd":
        assert obs["depth"].shape == (2, 240, 320) and obs["depth"].dtype == np.float32
        assert obs["rgb"].shape == (2, 240, 320, 3) and obs["rgb"].dtype == np.uint8
        assert (obs["depth"] > 0).any() and (obs["depth"] == 0).any()  # the table, then nothing
    else:
        points, labels, valid = obs["points"], obs["labels"], obs["valid"]
        assert points.shape == (300, 3) and labels.shape == (300,) and valid.shape == (300,)
        assert points.dtype == np.float32 and labels.dtype == np.int8 and valid.dtype == np.int8
        real = valid.astype(bool)
        assert real.sum() == 300 and info["points_dropped"] > 0  # the cloud is larger than 300 points
        if mode == "camera":
            assert set(np.unique(labels[real])) == {0, 1}
        else:
            assert (labels == -1).all()
    # Padding: zeros, label -1, valid 0.
    env = make(mode, **SHORT)
    obs, info = env.reset(seed=3)
    if mode != "rgbd":
        pad = obs["valid"] == 0
        assert pad.any() and info["points_dropped"] == 0
        assert (obs["points"][pad] == 0).all() and (obs["labels"][pad] == -1).all()


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_same_observations(mode: str) -> None:
    actions = random_actions(0, 4)
    a = episode(make(mode, perception=NOISY, **SHORT), 11, actions)
    b = episode(make(mode, perception=NOISY, **SHORT), 11, actions)
    assert len(a) == len(b) == 5
    for x, y in zip(a, b):
        assert_same(x, y)
    if mode != "rgbd":  # (the images carry no noise: depth noise enters at back-projection)
        # Another seed draws other noise.
        c = episode(make(mode, perception=NOISY, **SHORT), 12, actions)
        assert not np.array_equal(a[0]["points"], c[0]["points"])


@pytest.mark.parametrize("mode", ["camera", "rgbd"])
def test_get_state_and_pickling_continue_identically(mode: str) -> None:
    env = make(mode, perception=NOISY, max_steps=6)
    actions = random_actions(1, 6)
    env.reset(seed=5)
    env.step(actions[0])
    state = env.get_state()  # the perceiver's noise stream and tracker are part of it
    pickled = pickle.loads(pickle.dumps(env))
    rest = [env.step(a) for a in actions[1:4]]

    other = make(mode, perception=NOISY, max_steps=6)
    other.reset(seed=99)  # another episode, then the snapshot
    other.set_state(pickle.loads(pickle.dumps(state)))
    for replay in (other, pickled):
        for a, (obs, reward, terminated, _, info) in zip(actions[1:4], rest):
            obs2, reward2, terminated2, _, info2 = replay.step(a)
            assert_same(obs, obs2)
            assert (reward, terminated, info["estimated_iou"]) == (reward2, terminated2, info2["estimated_iou"])

    # A state of a particles env, or of other perception settings, is refused.
    with pytest.raises(halffold.SnapshotError):
        other.set_state(halffold.HalfFoldEnv(max_steps=6).get_state())
    with pytest.raises(halffold.SnapshotError):
        make(mode, max_steps=6).set_state(state)
    with pytest.raises(halffold.SnapshotError):
        other.core.restore(b"not a state")


def test_estimated_iou_follows_the_true_iou() -> None:
    results = {}
    for mode in ("camera", "camera_nolabel"):
        env = make(mode)
        _, info = env.reset(seed=0)
        assert abs(info["estimated_iou"] - info["iou"]) < 0.05  # flat: both near 0
        agent = Triangular(env)
        obs, info = env.reset(seed=0)
        agent.reset(obs, info)
        terminated = False
        while not terminated:
            obs, _, terminated, _, info = env.step(agent.act(obs, info))
        results[mode] = (info["final_iou"], info["estimated_iou"])
    truth, labelled = results["camera"]
    truth_nl, nolabel = results["camera_nolabel"]
    assert truth == truth_nl and truth > 0.2
    assert abs(labelled - truth) < 0.1, results
    assert abs(labelled - truth) < abs(nolabel - truth), results  # labels beat the fold-line split


@pytest.mark.parametrize("mode", MODES)
def test_render_shows_the_cameras_and_the_cloud(mode: str) -> None:
    env = make(mode, render_mode="rgb_array", **SHORT)
    obs, _ = env.reset(seed=0)
    env.step(np.array([0.0, -0.6, 0.6], np.float32))
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8
    assert frame.shape == (240, 2 * 320 + 240, 3)  # two views, then the cloud panel
    panel = frame[:, 640:].reshape(-1, 3)
    if mode == "camera_nolabel":
        assert (panel == (170, 170, 170)).all(axis=1).sum() > 500  # unlabelled grey
    else:
        assert (panel == (220, 90, 60)).all(axis=1).sum() > 200  # upper orange
        assert (panel == (60, 125, 210)).all(axis=1).sum() > 200  # bottom blue
    # Rendering draws nothing from the noise stream.
    again = make(mode, **SHORT)
    again.reset(seed=0)
    a = np.array([0.2, -0.5, 0.1], np.float32)
    again.step(np.array([0.0, -0.6, 0.6], np.float32))
    assert_same(env.step(a)[0], again.step(a)[0])
    # Particles keep their own picture; render_camera needs a camera mode.
    particles = halffold.HalfFoldEnv(render_mode="rgb_array", **SHORT)
    particles.reset(seed=0)
    assert particles.render() is not None
    with pytest.raises(halffold.ConfigError):
        particles.render_camera()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"obs_mode": "cam"}, "obs_mode"),
        ({"obs_mode": "camera", "perception": {"voxel_size": -1}}, "perception.voxel_size"),
        ({"obs_mode": "camera", "perception": {"voxel": 0.01}}, "perception.voxel"),
        ({"obs_mode": "camera", "perception": {"render": {"radius": 1}}}, "perception.render.radius"),
        ({"obs_mode": "camera", "perception": {"max_points": "many"}}, "perception.max_points"),
        ({"obs_mode": "camera", "perception": {"max_points": 0}}, "perception.max_points"),
        ({"obs_mode": "camera", "perception": {"cameras": []}}, "perception.cameras"),
        ({"obs_mode": "camera", "perception": [("voxel_size", 0.01)]}, "perception"),
        ({"obs_mode": "particles", "perception": {"voxel_size": 0.01}}, "perception"),
        (
            {"obs_mode": "camera", "perception": {"label_noise": {"boundary_distance": 0.02, "flip_probability": 2}}},
            "perception.label_noise.flip_probability",
        ),
    ],
)
def test_bad_values_raise_config_errors_naming_the_field(kwargs: dict[str, Any], field: str) -> None:
    for factory in env_makers(**kwargs):
        with pytest.raises(halffold.ConfigError) as excinfo:
            factory()
        assert isinstance(excinfo.value, ValueError)
        assert excinfo.value.field == field
        assert field.split(".")[-1] in str(excinfo.value)


def test_rgbd_needs_cameras_of_one_size() -> None:
    cams = halffold.config.default_perception()["cameras"]
    cams[1]["intrinsics"] = {**cams[1]["intrinsics"], "width": 160, "cx": 80.0}
    make("camera", perception={"cameras": cams}, **SHORT).reset(seed=0)  # fine for clouds
    with pytest.raises(halffold.ConfigError) as excinfo:
        make("rgbd", perception={"cameras": cams})
    assert excinfo.value.field == "perception.cameras"


def test_perception_settings_size_the_spaces() -> None:
    cams = halffold.config.default_perception()["cameras"][:1]
    cams[0]["intrinsics"] = {"width": 160, "height": 120, "fx": 103.9, "fy": 103.9, "cx": 80.0, "cy": 60.0}
    env = make("rgbd", perception={"cameras": cams}, **SHORT)
    obs, _ = env.reset(seed=0)
    assert obs["depth"].shape == (1, 120, 160) and obs["rgb"].shape == (1, 120, 160, 3)
    assert obs in env.observation_space
    assert env.perception is not None and env.perception["cameras"][0]["intrinsics"]["width"] == 160


@pytest.mark.parametrize("mode", ["camera", "rgbd"])
def test_vector_env_i_equals_a_single_env(mode: str) -> None:
    n = 2
    kwargs: dict[str, Any] = {"perception": NOISY, "max_steps": 2}
    envs = gym.make_vec(
        "HalfFold-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        obs_mode=mode,
        render_mode="rgb_array",
        **kwargs,
    )
    singles = [make(mode, **kwargs) for _ in range(n)]
    obs, info = envs.reset(seed=7)
    assert obs in envs.observation_space
    done = [False] * n
    for i, s in enumerate(singles):
        o, inf = s.reset(seed=7 + i)
        assert_same({k: v[i] for k, v in obs.items()}, o)
        assert info["estimated_iou"][i] == np.float32(inf["estimated_iou"])
    for actions in random_actions(2, 5, shape=(n, 3)):  # across an autoreset
        obs, _, terminated, _, info = envs.step(actions)
        for i, s in enumerate(singles):
            if done[i]:
                o, inf = s.reset()
                done[i] = False
            else:
                o, _, done[i], _, inf = s.step(actions[i])
            assert_same({k: v[i] for k, v in obs.items()}, o)
            assert info["points_dropped"][i] == inf["points_dropped"]
    frames = envs.render()
    assert frames is not None and len(frames) == n and frames[0].shape == (240, 880, 3)
    envs.close()
