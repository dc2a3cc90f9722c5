"""halffold collect: the HDF5 round trip, seed reproducibility, replay against the env, windows."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("h5py")

from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402

CLOTH = {"resolution": 9}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("data")
    out = {}
    for name, seed, envs in (("a", 5, 3), ("b", 5, 2), ("c", 6, 3)):
        out[name] = d / f"{name}.h5"
        collect(out[name], 6, seed=seed, num_envs=envs, cloth=CLOTH, progress=False)
    return out


def test_the_same_seed_writes_the_same_bytes_whatever_the_batch(files: dict[str, Path]) -> None:
    assert _sha(files["a"]) == _sha(files["b"])
    assert _sha(files["a"]) != _sha(files["c"])


def test_ray_tasks_write_the_same_bytes(files: dict[str, Path], tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    # Chunks of 4 and 2 trajectories on a local Ray instance, started and shut down by collect.
    collect(tmp_path / "ray.h5", 6, seed=5, num_envs=3, cloth=CLOTH, progress=False, ray="", chunk=4)
    assert not ray.is_initialized()
    assert _sha(tmp_path / "ray.h5") == _sha(files["a"])


def test_collect_ray_without_ray_says_how_to_get_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from halffold.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["collect", "--out", str(tmp_path / "x.h5"), "--ray", "--quiet"]) == 2
    assert "pip install halffold[ray]" in capsys.readouterr().err


def test_round_trip_replays_on_the_env(files: dict[str, Path]) -> None:
    d = Trajectories.load(files["a"])
    assert len(d) == 6 and list(d.seed) == list(range(5, 11))
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    for i in (0, 4):
        obs, info = env.reset(seed=int(d.seed[i]))
        s, n = int(d.start[i]), int(d.length[i])
        assert np.array_equal(obs["points"], d.points[s]) and np.array_equal(obs["labels"], d.labels[i])
        for t in range(n):
            # the first T = 12 moves have norm v and face the place
            if t < 12:
                assert abs(np.linalg.norm(d.action[s + t]) - 0.03) < 1e-5
            obs, _r, terminated, _tr, info = env.step(d.action[s + t] / 0.03)
            assert np.array_equal(obs["points"], d.points[s + t + 1])
            assert np.array_equal(obs["gripper"], d.gripper[s + t + 1])
        assert terminated
        assert info["final_iou"] == pytest.approx(float(d.final_iou[i])) and d.iou[s + n] == d.final_iou[i]
        assert not d.action[s + n].any()
        assert d.elastic[i] == 40.0 and d.bending[i] == 60.0


def test_windows_hold_the_history_and_the_future(files: dict[str, Path]) -> None:
    d = Trajectories.load(files["a"])
    w = Windows(d, horizon=3, history=3)
    b = w.sample(np.arange(len(w)))
    i, s, t = w.index[1]
    upper = d.labels[i] == 1
    assert w.num_points == int(upper.sum())
    np.testing.assert_array_equal(b["points"][1], d.points[s + t][upper])
    np.testing.assert_array_equal(b["target"][1, 2], d.points[s + t + 3][upper])
    np.testing.assert_array_equal(b["action"][1], d.action[s + t : s + t + 3])
    # t = 1: frames (0, 0, 0, 1) with actions (0, 0, a0, 0)
    assert t == 1
    np.testing.assert_array_equal(b["hist_points"][1, 0], d.points[s][upper])
    np.testing.assert_array_equal(b["hist_points"][1, 3], d.points[s + 1][upper])
    np.testing.assert_array_equal(b["hist_action"][1], np.stack([np.zeros(3), np.zeros(3), d.action[s], np.zeros(3)]))
    whole = Windows(d, labels=False)
    assert whole.num_points == d.points.shape[1]


def test_collect_options_reach_the_env(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    collect(path, 3, seed=0, num_envs=3, cloth=CLOTH, randomize=True, steps=4, camera=True, progress=False)
    d = Trajectories.load(path)
    assert len(set(d.elastic.tolist())) == 3 and ((d.elastic >= 20) & (d.elastic <= 100)).all()
    import h5py

    with h5py.File(path) as f:
        assert f["camera/points"].shape[0] == len(d.points)
        valid = f["camera/valid"][()].astype(bool)
        assert valid.any(axis=1).all() and set(np.unique(f["camera/labels"][()][valid])) <= {0, 1}


def test_the_cli_writes_the_same_file_as_the_function(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from halffold.cli import main

    assert (
        main(
            [
                "collect",
                "--out",
                str(tmp_path / "cli.h5"),
                "--trajectories",
                "2",
                "--resolution",
                "9",
                "--seed",
                "4",
                "--envs",
                "2",
                "--quiet",
            ]
        )
        == 0
    )
    assert "2 trajectories" in capsys.readouterr().out
    collect(tmp_path / "fn.h5", 2, seed=4, num_envs=1, cloth=CLOTH, progress=False)
    a, b = Trajectories.load(tmp_path / "cli.h5"), Trajectories.load(tmp_path / "fn.h5")
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.action, b.action)


def test_a_trajectory_is_the_random_baselines_episode(files: dict[str, Path]) -> None:
    """Trajectory k of `collect(seed=s)` is episode k of `Random(env, seed=s)` on an env reset with
    seed s + k: one sampler for the dataset and the leaderboard's Random row."""
    from halffold.baselines import Random

    d = Trajectories.load(files["a"])
    env = gym.make("HalfFold-v0", cloth=CLOTH)
    agent = Random(env, seed=5)
    for k in range(3):
        obs, info = env.reset(seed=5 + k)
        agent.reset(obs, info)
        s, n = int(d.start[k]), int(d.length[k])
        for t in range(n):
            assert np.allclose(agent.act(obs, info) * 0.03, d.action[s + t], atol=1e-8)
            obs, _r, _term, _tr, info = env.step(d.action[s + t] / 0.03)
    assert '"sampler": "RandomPolicy (halffold-baselines)"' in d.attrs["collect"]
