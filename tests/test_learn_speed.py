"""What makes training and planning fast must not change what they compute: the graphs cached
per frame are the ones the model would build, a batch split into shards gives the batch's
gradient, and the compiled forward model predicts what the eager one does."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")

from conftest import TINY, tiny_model  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402
from halffold.learn.model import AdaFoldModel, Graph, model_config  # noqa: E402
from halffold.learn.train import ShardedStep, _loss, to_tensors  # noqa: E402

CLOTH = {"resolution": 9}


@pytest.fixture(scope="module")
def windows(tmp_path_factory: pytest.TempPathFactory) -> Windows:
    path = tmp_path_factory.mktemp("speed") / "d.h5"
    collect(path, 4, seed=0, cloth=CLOTH, progress=False)
    return Windows(Trajectories.load(path), 3, 3, to_end=False)


def _model(seed: int = 0) -> AdaFoldModel:
    return tiny_model(seed)


def test_the_cached_graphs_are_the_ones_the_model_builds(windows: Windows) -> None:
    model = _model()
    windows.precompute_graphs(model)
    batch = windows.sample(np.arange(0, len(windows), 3))
    t = to_tensors(batch, "cpu")
    cached, hist = Graph.from_batch(t), Graph.from_batch(t, "hist_")
    assert cached is not None and hist is not None
    fresh = model.forward_model.graph(t["points"])
    for name, a, b in zip(Graph._fields, cached, fresh):
        assert torch.equal(a, b), name
    fresh_hist = model.forward_model.graph(t["hist_points"][:, 1])
    for name, a, b in zip(Graph._fields, hist, fresh_hist):
        assert torch.equal(a[:, 1], b), name
    # and so the predictions with the cached graphs are those computed from scratch
    with torch.no_grad():
        with_cache = model.forward_batch(t)
        bare = {k: v for k, v in t.items() if k in ("hist_points", "hist_gripper", "hist_action")}
        bare.update({k: t[k] for k in ("points", "gripper", "action")})
        assert torch.equal(with_cache, model.forward_batch(bare))


def test_the_graphs_are_kept_for_the_next_run_on_the_same_data(tmp_path: Path, windows: Windows) -> None:
    model = _model()
    first = Windows(windows.data, 3, 3)
    first.precompute_graphs(model, cache=tmp_path)
    (kept,) = (tmp_path / "graphs").glob("*.npz")
    again = Windows(windows.data, 3, 3)
    again.precompute_graphs(_model(seed=1), cache=tmp_path)  # other weights: the same graphs
    assert first.graphs is not None and again.graphs is not None
    for name in first.graphs:
        assert np.array_equal(first.graphs[name], again.graphs[name]), name
    assert list((tmp_path / "graphs").glob("*.npz")) == [kept]
    # other graph settings or other frames: another file
    cfg = model_config("small", **{**TINY, "k": 4})
    cfg["num_points"] = 40
    Windows(windows.data, 3, 3).precompute_graphs(AdaFoldModel(cfg), cache=tmp_path)
    Windows(windows.data.subset(np.arange(2)), 3, 3).precompute_graphs(model, cache=tmp_path)
    assert len(list((tmp_path / "graphs").glob("*.npz"))) == 3
    # a mix of files reads each file's graphs: adding a file to a mix builds that file's only
    joined = Trajectories.concat([windows.data, windows.data.subset(np.arange(2))])
    assert joined.parts == (len(windows.data.points), int(windows.data.length[:2].sum()) + 2)
    mixed, fresh = Windows(joined, 3, 3), Windows(dataclasses.replace(joined, parts=None), 3, 3)
    mixed.precompute_graphs(model, cache=tmp_path)
    assert len(list((tmp_path / "graphs").glob("*.npz"))) == 3
    fresh.precompute_graphs(model, cache=None)
    assert mixed.graphs is not None and fresh.graphs is not None
    for name in fresh.graphs:
        assert np.array_equal(mixed.graphs[name], fresh.graphs[name]), name


def _grads(model: AdaFoldModel) -> list[torch.Tensor]:
    return [p.grad.clone() for p in model.parameters() if p.grad is not None]


@pytest.mark.parametrize("to_end", [False, True])
def test_shards_give_the_whole_batchs_gradient(tmp_path: Path, windows: Windows, to_end: bool) -> None:
    torch.set_num_threads(1)
    w = Windows(windows.data, 6 if to_end else 3, 3, to_end=to_end)
    model = _model()
    w.precompute_graphs(model)
    batch = w.sample(np.arange(0, len(w), 2)[:11])  # odd: the shards differ in size
    model.zero_grad()
    loss, _ = _loss(model, to_tensors(batch, "cpu"))
    loss.backward()
    whole = _grads(model)

    runs = []
    for _ in range(2):
        m = _model()
        step = ShardedStep(m, torch.optim.SGD(m.parameters(), lr=0.0), shards=2)
        got = step(batch, "cpu")
        step.close()
        assert got == pytest.approx(float(loss.detach()), rel=1e-5)
        runs.append(_grads(m))
    for a, b in zip(whole, runs[0]):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-7)
    for a, b in zip(runs[0], runs[1]):  # two threads adding into .grad: the same bits every time
        assert torch.equal(a, b)


def test_a_compiled_forward_model_predicts_what_the_eager_one_does() -> None:
    pytest.importorskip("torch._inductor")
    model = _model().eval()
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(40, 3, generator=g) * 0.2
    grip = torch.tensor([0.1, 0.1, 0.02])
    actions = torch.randn(6, 5, 3, generator=g) * 0.01
    lengths = torch.tensor([5, 4, 5, 3, 5, 2])
    actions[torch.arange(5)[None] >= lengths[:, None]] = 0.0
    paths = grip + actions.cumsum(1)
    z = torch.randn(1, 4, generator=g)
    eager = model.predict_candidates(pos, grip, actions, paths, lengths, z)
    compiled = torch.compile(model.forward_model, dynamic=True)
    try:
        got = model.predict_candidates(pos, grip, actions, paths, lengths, z, forward=compiled)
    except Exception as err:  # no C++ compiler on this machine: torch.compile cannot run here
        pytest.skip(f"torch.compile does not run here: {str(err).splitlines()[0]}")
    assert torch.allclose(eager, got, atol=1e-6)


def test_boolean_settings_are_read_not_taken_for_true() -> None:
    import gymnasium as gym
    import halffold  # noqa: F401
    from halffold.learn.agents import AdaFold

    env = gym.make("HalfFold-v0")
    with pytest.raises(ValueError, match="compile must be true or false"):
        AdaFold(env, _model(), compile="fast")
    # An agent spec's string booleans are read, not taken for true because they are not empty.
    agent = AdaFold(env, _model(), zero_z="False", open_loop="false")
    assert agent.zero_z is False and agent.config["open_loop"] is False
    assert AdaFold(env, _model(), zero_z="True", open_loop=1).config["open_loop"] is True
    with pytest.raises(ValueError, match="zero_z must be true or false"):
        AdaFold(env, _model(), zero_z="no")


def test_halffold_cache_lists_and_clears_the_graphs(
    windows: Windows, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from halffold.cli import main
    from halffold.data.windows import cache_dir

    monkeypatch.setenv("HALFFOLD_CACHE", str(tmp_path))
    Windows(windows.data, 3, 3).precompute_graphs(_model())  # the default cache: $HALFFOLD_CACHE
    assert len(list(cache_dir().glob("*.npz"))) == 1 and cache_dir() == tmp_path / "graphs"
    assert main(["cache"]) == 0 and "1 graph files" in capsys.readouterr().out
    assert main(["cache", "--clear"]) == 0 and "removed 1 graph files" in capsys.readouterr().out
    assert not list(cache_dir().glob("*.npz"))


def test_halffold_cache_removes_the_least_recently_used_graphs(
    windows: Windows, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import os
    import time

    from halffold.cli import main
    from halffold.data.windows import cache_dir

    monkeypatch.setenv("HALFFOLD_CACHE", str(tmp_path))
    Windows(windows.data, 3, 3).precompute_graphs(_model())
    (built,) = cache_dir().glob("*.npz")
    day = 86400.0
    now = time.time()
    for name, age in (("a", 10.0), ("b", 5.0)):  # two older entries of the built one's size
        other = cache_dir() / f"{name}.npz"
        other.write_bytes(built.read_bytes())
        os.utime(other, (now - age * day, now - age * day))
    os.utime(built, (now - 20.0 * day, now - 20.0 * day))
    # a run that reads an entry marks it used: the built one is now the most recent
    Windows(windows.data, 3, 3).precompute_graphs(_model())
    assert built.stat().st_mtime > now - day
    assert main(["cache", "--older-than", "7"]) == 0 and "removed 1 graph files" in capsys.readouterr().out
    assert sorted(f.name for f in cache_dir().glob("*.npz")) == sorted(["b.npz", built.name])
    size = built.stat().st_size
    assert main(["cache", "--max-mib", str(1.5 * size / 2**20)]) == 0  # room for one: the older goes
    assert [f.name for f in cache_dir().glob("*.npz")] == [built.name]
    with pytest.raises(SystemExit):
        main(["cache", "--older-than", "-1"])
    assert "--older-than must be a finite number >= 0, got '-1'" in capsys.readouterr().err
