"""On-policy data: `halffold collect --policy` writes a registry agent's trajectories (with its
exploration noise) in the one schema the model trains on."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("h5py")

from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402

CLOTH = {"resolution": 9}


def test_a_policys_trajectories_replay_and_carry_its_noise(tmp_path: Path) -> None:
    clean = collect(tmp_path / "clean.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", progress=False)
    noisy = collect(tmp_path / "noisy.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", noise=0.3, progress=False)
    a, b = Trajectories.load(clean["path"]), Trajectories.load(noisy["path"])
    assert a.seed.tolist() == [5, 6] and a.attrs["collect"].count('"policy": "tuned-shape"') == 1
    # the fixed shape repeats itself on the same cloth; the noise moves it off its path
    assert np.allclose(a.action[: a.length[0]], a.action[a.start[1] : a.start[1] + a.length[1]], atol=2e-3)
    k = int(min(a.length[0], b.length[0]))
    assert not np.allclose(a.action[:k], b.action[:k], atol=2e-3)
    # actions are the gripper's moves: the frames chain
    n = int(a.length[0])
    assert np.allclose(a.gripper[1 : n + 1], a.gripper[:n] + a.action[:n], atol=1e-5)
    again = collect(tmp_path / "again.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", noise=0.3, progress=False)
    assert Path(again["path"]).read_bytes() == Path(noisy["path"]).read_bytes()


def _bar_updates(monkeypatch: pytest.MonkeyPatch, run: Any) -> list[float]:
    """What ``run()`` adds to its progress bars, update by update."""
    from tqdm import tqdm

    seen: list[float] = []
    update = tqdm.update

    def counted(bar: tqdm, n: float = 1) -> bool | None:
        seen.append(n)
        return update(bar, n)

    with monkeypatch.context() as m:
        m.setattr(tqdm, "update", counted)
        run()
    return seen


def test_a_pool_of_processes_writes_the_same_file_and_moves_the_bar_per_trajectory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    opts = dict(seed=5, cloth=CLOTH, policy="tuned-shape", noise=0.3)
    one = collect(tmp_path / "one.h5", 3, progress=False, **opts)
    assert _bar_updates(monkeypatch, lambda: collect(tmp_path / "pool.h5", 3, jobs=2, **opts)) == [1, 1, 1]
    assert (tmp_path / "pool.h5").read_bytes() == Path(one["path"]).read_bytes()


def test_an_unknown_policy_names_the_known_ones(tmp_path: Path) -> None:
    with pytest.raises(KeyError, match="tuned-shape"):
        collect(tmp_path / "x.h5", 1, policy="nonsense", progress=False)
    with pytest.raises(ValueError, match="noise"):
        collect(tmp_path / "x.h5", 1, policy="triangular", noise=float("nan"), progress=False)


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    torch = pytest.importorskip("torch")
    from halffold.learn.model import AdaFoldModel, model_config, save

    torch.manual_seed(0)
    tiny = {"sa1": [8, 8], "sa2": [8, 8], "global": [16], "fp3": [8], "fp2": [8], "fp1": [8], "head": [8]}
    model = AdaFoldModel(model_config("small", **tiny, rnn=8, z_mlp=8, z_dim=4))
    path, _ = save(model, tmp_path_factory.mktemp("model") / "tiny.safetensors")
    return path


def test_a_pools_bar_counts_trajectories_not_their_branches(
    tmp_path: Path, tiny_model: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = {"model": str(tiny_model), "candidates": 6, "horizon": 3}
    opts = dict(seed=3, cloth=CLOTH, policy="adafold", policy_config=config, branches=2, jobs=2)
    assert _bar_updates(monkeypatch, lambda: collect(tmp_path / "b.h5", 2, **opts)) == [1, 1]
    assert len(Trajectories.load(tmp_path / "b.h5").seed) > 2  # the branches are there


def test_branches_are_the_planners_candidates_run_from_the_true_state(tmp_path: Path, tiny_model: Path) -> None:
    from halffold.data.windows import Windows

    opts = dict(cloth=CLOTH, policy="adafold", progress=False, branches=2)
    opts["policy_config"] = {"model": str(tiny_model), "candidates": 6, "horizon": 3}
    summary = collect(tmp_path / "b.h5", 1, seed=3, **opts)
    d = Trajectories.load(summary["path"])
    parent, kids = 0, np.arange(1, len(d))
    assert d.first_window[parent] == 0 and len(kids) >= 2 and len(kids) % 2 == 0
    assert set(d.seed.tolist()) == {3}
    steps = d.first_window[kids]
    assert np.array_equal(steps, np.sort(steps)) and (np.bincount(steps) <= 2).all()  # 2 per planned step
    p0 = int(d.start[parent])
    moved_off = 0
    for i in kids:
        s, t, n = int(d.start[i]), int(d.first_window[i]), int(d.length[i])
        # its history is the parent's frames up to the step it branches at
        assert np.array_equal(d.points[s : s + t + 1], d.points[p0 : p0 + t + 1])
        assert np.array_equal(d.gripper[s : s + t + 1], d.gripper[p0 : p0 + t + 1])
        # then its own moves, chained, run to the episode's end
        assert np.allclose(d.gripper[s + 1 : s + n + 1], d.gripper[s : s + n] + d.action[s : s + n], atol=1e-5)
        assert np.isfinite(d.final_iou[i])
        moved_off += not np.array_equal(d.gripper[s + t + 1], d.gripper[p0 + t + 1])
    assert moved_off > 0  # the candidates are not the parent's own path
    # training windows start at each trajectory's first_window
    w = Windows(d, 3, 3, to_end=True)
    assert len(w) == int((d.length - d.first_window).sum())
    again = collect(tmp_path / "again.h5", 1, seed=3, **opts)
    assert Path(again["path"]).read_bytes() == Path(summary["path"]).read_bytes()


def test_branches_need_a_policy_that_plans_with_a_python_model(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="planning policy"):
        collect(tmp_path / "x.h5", 1, branches=2, progress=False)
    with pytest.raises(ValueError, match="Python model"):
        collect(tmp_path / "x.h5", 1, cloth=CLOTH, policy="tuned-shape", branches=2, progress=False)
    with pytest.raises(ValueError, match="branches must be an integer"):
        collect(tmp_path / "x.h5", 1, cloth=CLOTH, policy="adafold", branches=-1, progress=False)


def test_files_written_before_first_window_read_as_zero(tmp_path: Path) -> None:
    h5py = pytest.importorskip("h5py")
    path = collect(tmp_path / "old.h5", 2, seed=0, cloth=CLOTH, progress=False)["path"]
    with h5py.File(path, "a") as f:
        del f["traj/first_window"]
    assert Trajectories.load(path).first_window.tolist() == [0, 0]
