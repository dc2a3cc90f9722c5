"""The group loss: windows that share an observation (a trajectory of ``collect --branches`` and
its branches at the step they branch off, as the candidates of one planning step do) are found,
augmented alike, kept in one shard, and trained on what sets them apart, not on their common
error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")

from conftest import TINY, tiny_model  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402
from halffold.learn.model import AdaFoldModel, save  # noqa: E402
from halffold.learn.train import (  # noqa: E402
    Augment,
    ShardedStep,
    Terms,
    TrainConfig,
    _group_error,
    _loss,
    augment,
    to_tensors,
    train,
)

CLOTH = {"resolution": 9}


def _model(seed: int = 0) -> AdaFoldModel:
    return tiny_model(seed)


@pytest.fixture(scope="module")
def branches(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("groups")
    model, _ = save(_model(), d / "tiny.safetensors")
    opts = dict(cloth=CLOTH, policy="adafold", progress=False, branches=3)
    opts["policy_config"] = {"model": str(model), "candidates": 6, "horizon": 3}
    collect(d / "train.h5", 2, seed=3, **opts)
    collect(d / "val.h5", 1, seed=900, **opts)
    collect(d / "plain.h5", 2, seed=0, cloth=CLOTH, progress=False)
    return {"train": d / "train.h5", "val": d / "val.h5", "plain": d / "plain.h5", "dir": d}


def test_a_parent_and_its_branches_form_one_group_per_step(branches: dict[str, Path]) -> None:
    d = Trajectories.load(branches["train"])
    w = Windows(d, 6, 3, to_end=True)
    groups = w.groups()
    _, parents = np.unique(d.seed, return_index=True)  # each parent comes before its branches
    kids = np.setdiff1d(np.arange(len(d)), parents)
    # one group per (parent, step) a branch starts at, holding the parent's window and the branches'
    starts = {(int(d.seed[i]), int(d.first_window[i])) for i in kids}
    assert len(np.unique(groups[groups >= 0])) == len(starts)
    for gid in np.unique(groups[groups >= 0]):
        rows = np.flatnonzero(groups == gid)
        b = w.sample(rows)
        assert len(rows) >= 2 and len(set(w.index[rows, 2].tolist())) == 1  # one step
        assert (b["hist_points"] == b["hist_points"][:1]).all() and (b["points"] == b["points"][:1]).all()
        assert not (b["action"] == b["action"][:1]).all()  # the actions ahead set them apart
    # a branch's later windows, and data with no branches, stand alone
    later = np.flatnonzero(np.isin(w.index[:, 0], kids) & (w.index[:, 2] > d.first_window[w.index[:, 0]]))
    assert (groups[later] == -1).all()
    plain = Windows(Trajectories.load(branches["plain"]), 3, 3)
    assert (plain.groups() == -1).all()


def test_a_group_is_augmented_alike(branches: dict[str, Path]) -> None:
    w = Windows(Trajectories.load(branches["train"]), 6, 3, to_end=True)
    groups = w.groups()
    rows = np.concatenate([np.flatnonzero(groups == 0), np.flatnonzero(groups == -1)[:3]])
    batch = {**w.sample(rows), "group": groups[rows]}
    out = augment(batch, np.random.default_rng(0), Augment(noise=0.002))
    g = out["group"] == 0
    assert (out["points"][g] == out["points"][g][:1]).all() and (
        out["hist_points"][g] == out["hist_points"][g][:1]
    ).all()
    assert not np.allclose(out["points"][g][0], batch["points"][g][0])  # moved and noisy
    lone = out["points"][~g]
    assert not np.allclose(lone[0] - batch["points"][~g][0], lone[1] - batch["points"][~g][1])  # each its own
    # without groups, the draws are those of before (one transform per window)
    bare = {k: v for k, v in batch.items() if k != "group"}
    a, b = augment(bare, np.random.default_rng(1), Augment()), augment(bare, np.random.default_rng(1), Augment())
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_the_group_error_ignores_what_a_group_shares() -> None:
    rng = np.random.default_rng(0)
    target = torch.as_tensor(rng.normal(size=(5, 4, 7, 3)), dtype=torch.float32)
    group = torch.tensor([0, 0, 0, 1, -1])
    mask = torch.ones(5, 4)
    mask[1, 2:] = 0.0  # window 1 ends after two steps
    t = {"target": target, "group": group, "mask": mask}
    shared = torch.zeros_like(target)
    shared[:3] = torch.as_tensor(rng.normal(size=(4, 7, 3)), dtype=torch.float32)  # one bias for group 0
    err, count = _group_error(target + shared, t)
    assert torch.allclose(err, torch.zeros(4), atol=1e-10)
    # groups of one (group 1, the lone window, group 0 where only one window is left) do not count
    assert count.tolist() == [3.0, 3.0, 2.0, 2.0]
    moved = target.clone()
    moved[0, 3] += 0.1  # one window's last step off: the group error sees it
    err, _ = _group_error(moved, t)
    assert err[3] > 0 and torch.allclose(err[:3], torch.zeros(3))


def test_shards_keep_groups_whole_and_give_the_batchs_gradient(branches: dict[str, Path]) -> None:
    torch.set_num_threads(1)
    w = Windows(Trajectories.load(branches["train"]), 6, 3, to_end=True)
    model = _model()
    w.precompute_graphs(model)
    groups = w.groups()
    rows = np.concatenate([np.flatnonzero(groups == -1)[:5], np.flatnonzero(groups == 0), np.flatnonzero(groups == 1)])
    batch = {**w.sample(rows), "group": groups[rows]}
    model.zero_grad()
    loss, _ = _loss(model, to_tensors(batch, "cpu"), terms=Terms(group=10.0))
    plain, _ = _loss(model, to_tensors(batch, "cpu"))
    assert float(loss.detach()) > float(plain.detach())  # the group term adds
    loss.backward()
    whole = [p.grad.clone() for p in model.parameters() if p.grad is not None]
    m = _model()
    step = ShardedStep(m, torch.optim.SGD(m.parameters(), lr=0.0), shards=2, group_weight=10.0)
    parts = step._parts(batch)
    assert len(parts) == 2
    for gid in (0, 1):  # each group whole in one shard
        assert sorted(int((p["group"] == gid).sum()) for p in parts)[0] == 0
    assert step(batch, "cpu") == pytest.approx(float(loss.detach()), rel=1e-5)
    step.close()
    for a, b in zip(whole, [p.grad for p in m.parameters() if p.grad is not None]):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-7)


def test_training_with_the_group_loss_records_it(branches: dict[str, Path]) -> None:
    torch.set_num_threads(1)
    cfg = TrainConfig(
        data=str(branches["train"]),
        val_data=str(branches["val"]),
        out=str(branches["dir"] / "run"),
        epochs=2,
        samples_per_epoch=16,
        batch=8,
        horizon=6,
        to_end=True,
        threads=1,
        progress=False,
        model=dict(TINY),
        group_loss=5.0,
        group_batch=2,
    )
    record = train(cfg)
    assert all(h["val_group"] is not None and h["val_group"] >= 0 for h in record["history"])
    best = record["best"]
    assert best["val_score"] == pytest.approx(best["val_loss"] + 5.0 * record["history"][best["epoch"]]["val_group"])
    with pytest.raises(ValueError, match="collect --branches"):
        train(TrainConfig(**{**cfg.__dict__, "data": str(branches["plain"]), "val_data": None}))
    with pytest.raises(ValueError, match="group_loss must be"):
        train(TrainConfig(**{**cfg.__dict__, "group_loss": -1.0}))


def test_cloth_groups_replay_one_episode_on_several_cloths(tmp_path: Path) -> None:
    collect(tmp_path / "cg.h5", 6, seed=11, cloth=CLOTH, cloth_groups=3, progress=False)
    d = Trajectories.load(tmp_path / "cg.h5")
    assert d.seed.tolist() == [11, 11, 11, 12, 12, 12]
    for members in (range(0, 3), range(3, 6)):
        first = [int(d.start[i]) for i in members]
        moves = [d.action[s : s + int(d.length[i])] for s, i in zip(first, members)]
        assert all(np.array_equal(moves[0], m) for m in moves)  # the same moves
        assert all(np.array_equal(d.gripper[first[0]], d.gripper[s]) for s in first)  # from the same pose
        assert len({(float(d.elastic[i]), float(d.bending[i])) for i in members}) == 3  # on three cloths
        assert all(20.0 <= float(d.elastic[i]) <= 100.0 and 20.0 <= float(d.bending[i]) <= 100.0 for i in members)
    # each window grouped with the same step of its two siblings, which differ by their cloth
    w = Windows(d, 3, 3, to_end=True)
    groups = w.groups()
    assert (groups >= 0).all() and (np.bincount(groups) == 3).all()
    rows = np.flatnonzero(groups == 0)
    assert len(set(w.index[rows, 2].tolist())) == 1 and len(set(d.seed[w.index[rows, 0]].tolist())) == 1
    b = w.sample(rows)
    assert (b["action"] == b["action"][:1]).all() and not (b["target"] == b["target"][:1]).all()
    # the same file again: the same bytes of data
    collect(tmp_path / "again.h5", 6, seed=11, cloth=CLOTH, cloth_groups=3, progress=False, num_envs=2)
    again = Trajectories.load(tmp_path / "again.h5")
    assert np.array_equal(again.points, d.points) and np.array_equal(again.elastic, d.elastic)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cloth_groups": 1}, "cloth_groups must be an integer >= 2"),
        ({"cloth_groups": 2, "randomize": True}, "leave randomize off"),
        ({"cloth_groups": 2, "policy": "tuned-shape"}, "reacts to its cloth"),
    ],
)
def test_cloth_groups_refuse_what_they_cannot_replay(tmp_path: Path, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        collect(tmp_path / "x.h5", 4, cloth=CLOTH, progress=False, **kwargs)
