"""The cloth reader: (elastic, bending) read linearly from an episode's first frame, joined to z."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")
pytest.importorskip("safetensors")

from conftest import TINY, tiny_model  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402
from halffold.learn.model import Graph, load  # noqa: E402
from halffold.learn.reader import ClothReader, normalised_cloth  # noqa: E402
from halffold.learn.train import Augment, TrainConfig, to_tensors, train  # noqa: E402

CLOTH = {"resolution": 9}


@pytest.fixture(scope="module")
def cloths(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("reader")
    collect(d / "train.h5", 48, steps=2, seed=0, num_envs=4, cloth=CLOTH, randomize=True, progress=False)
    collect(d / "val.h5", 12, steps=2, seed=5000, num_envs=4, cloth=CLOTH, randomize=True, progress=False)
    collect(d / "one.h5", 12, steps=2, seed=0, num_envs=4, cloth=CLOTH, progress=False)
    return {"train": d / "train.h5", "val": d / "val.h5", "one": d / "one.h5", "dir": d}


def _tiny_reader_run(cloths: dict[str, Path], out: Path, **settings: Any) -> TrainConfig:
    """One epoch of 16 samples of a tiny model with a cloth reader, on the module's cloths."""
    return TrainConfig(
        data=str(cloths["train"]),
        val_data=str(cloths["val"]),
        out=str(out),
        epochs=1,
        samples_per_epoch=16,
        batch=8,
        horizon=2,
        threads=1,
        progress=False,
        model={**TINY, "cloth_reader": True},
        **settings,
    )


def test_the_reader_reads_held_out_cloths_from_their_first_frame(cloths: dict[str, Path]) -> None:
    fit, val = (Windows(Trajectories.load(cloths[k]), 1, 1) for k in ("train", "val"))
    reader = ClothReader(fit.num_points)
    chosen = reader.fit(*fit.first_frames())
    assert chosen["r2_elastic"] > 0.9 and chosen["r2_bending"] > 0.9, chosen
    points, gripper, cloth = val.first_frames()
    with torch.no_grad():
        pred = reader(torch.as_tensor(points, dtype=torch.float32), torch.as_tensor(gripper, dtype=torch.float32))
    truth = normalised_cloth(cloth)
    err = np.abs(pred.numpy() - truth).max(axis=0)
    assert (err < 0.15).all(), err  # within 6 N/m (0.15 of the normalised range) of stiffnesses spread over 80
    with pytest.raises(ValueError, match="many cloths, got 1"):
        ClothReader(fit.num_points).fit(*Windows(Trajectories.load(cloths["one"]), 1, 1).first_frames())
    with pytest.raises(ValueError, match="reads a first frame of"):
        reader(torch.zeros(2, fit.num_points + 1, 3), torch.zeros(2, 3))


def test_adding_a_reader_changes_no_prediction_until_training(cloths: dict[str, Path]) -> None:
    w = Windows(Trajectories.load(cloths["train"]), 2, 3)
    model = tiny_model(0, num_points=w.num_points).eval()
    batch = to_tensors(w.sample(np.arange(6)), "cpu")
    with torch.no_grad():
        before = model.forward_batch(batch)
        z_before = model.encode_batch(batch)
    model.add_cloth_reader(w.num_points).fit(*w.first_frames())
    with torch.no_grad():
        after = model.forward_batch(batch)
        z = model.encode_batch(batch)
    # f_θ's two new inputs start at zero weights: the same predictions, to the float32 rounding of a
    # wider matrix product (a micrometre; a weight that is not zero moves them by millimetres)
    torch.testing.assert_close(after, before, rtol=0.0, atol=1e-6)
    assert z.shape == (6, z_before.shape[1] + 2) and torch.equal(z[:, :-2], z_before)
    # the last two numbers of z: the cloth of each window's episode
    np.testing.assert_allclose(z[:, -2:].numpy(), normalised_cloth(w.sample(np.arange(6))["cloth"]), atol=0.15)
    with pytest.raises(ValueError, match="pass first="):
        model.encode(batch["hist_points"], batch["hist_gripper"], batch["hist_action"])
    model.config["cloth_gain"] = 10.0  # f_θ sees the cloth ten times larger, z's own part unchanged
    with torch.no_grad():
        gained = model.encode_batch(batch)
    assert torch.equal(gained[:, :-2], z_before)
    torch.testing.assert_close(gained[:, -2:], 10.0 * z[:, -2:])


def test_accuracy_says_how_much_the_model_uses_the_cloth(cloths: dict[str, Path]) -> None:
    from halffold.learn.evaluate import accuracy

    w = Windows(Trajectories.load(cloths["val"]), 2, 3)
    model = tiny_model(0, num_points=w.num_points).eval()
    model.add_cloth_reader(w.num_points).fit(*Windows(Trajectories.load(cloths["train"]), 1, 1).first_frames())
    unused = accuracy(model, w)
    # f_θ's cloth inputs at zero weights: another cloth, or the centre, predicts the same
    assert unused["model, cloth shuffled"] == pytest.approx(unused["model"], rel=1e-6)
    assert unused["model, cloth at the centre"] == pytest.approx(unused["model"], rel=1e-6)
    torch.manual_seed(0)
    with torch.no_grad():  # a model that leans on its cloth inputs
        model.forward_model.sample_bias.weight[:, -2:].normal_(0.0, 10.0)
        model.forward_model.fp1.net[0].weight[:, -2:].normal_(0.0, 10.0)
    used = accuracy(model, w)
    assert used["model, cloth shuffled"]["mse2"] != pytest.approx(used["model"]["mse2"], rel=1e-3)
    assert "model, cloth shuffled" not in accuracy(tiny_model(0, num_points=w.num_points).eval(), w)


def test_the_cloths_film_starts_silent_then_scales_by_the_cloth(cloths: dict[str, Path], tmp_path: Path) -> None:
    from halffold.learn.model import save

    w = Windows(Trajectories.load(cloths["val"]), 2, 3)
    model = tiny_model(0, num_points=w.num_points).eval()
    with pytest.raises(ValueError, match="add the reader first"):
        model.add_cloth_film()
    model.add_cloth_reader(w.num_points).fit(*Windows(Trajectories.load(cloths["train"]), 1, 1).first_frames())
    batch = to_tensors(w.sample(np.arange(6)), "cpu")
    with torch.no_grad():
        before = model.forward_batch(batch)
        model.add_cloth_film()
        assert torch.equal(model.forward_batch(batch), before)  # zero weights: the same predictions
        model.forward_model.film.weight.normal_(0.0, 1.0)
        filmed_weight = model.forward_model.film.weight.clone()
        filmed = model.forward_batch(batch)
        z = model.encode_batch(batch)
        graph = model.forward_model.graph(batch["points"])
        centre = torch.cat([z[:, :-2], torch.zeros_like(z[:, -2:])], dim=1)
        at_centre = model.unroll(batch["points"], batch["gripper"], batch["action"], centre, graph)
    assert not torch.allclose(filmed, before)
    torch.testing.assert_close(at_centre, before)  # the range's centre (0, 0) scales by 1 and shifts by 0
    # the cloth's share of what sets the cloths apart: nothing for another cloth before the FiLM
    # weighed in, something after
    from halffold.learn.probe import cloth_effect

    same = [
        collect(tmp_path / f"c{e}.h5", 2, steps=2, seed=9, cloth={**CLOTH, "elastic": e}, progress=False)
        for e in (25.0, 95.0)
    ]
    joined = Windows(Trajectories.concat([Trajectories.load(c["path"]) for c in same]), 2, 3)
    effect = cloth_effect(model, joined)
    assert effect["swapped"] != pytest.approx(effect["explained"], abs=1e-6)
    with torch.no_grad():
        model.forward_model.film.weight.zero_()
    silent = cloth_effect(model, joined)
    assert silent["swapped"] == pytest.approx(silent["explained"], abs=1e-9)
    with torch.no_grad():
        model.forward_model.film.weight.copy_(filmed_weight)
    with torch.no_grad():  # a higher gain rescales f_θ's weights on the cloth: the same predictions
        model.forward_model.sample_bias.weight[:, -2:].normal_(0.0, 1.0)
        reference = model.forward_batch(batch)
        model.set_cloth_gain(10.0)
        torch.testing.assert_close(model.forward_batch(batch), reference, rtol=1e-5, atol=1e-7)
        assert model.config["cloth_gain"] == 10.0
        model.set_cloth_gain(1.0)
        filmed = model.forward_batch(batch)
    path, _ = save(model, tmp_path / "film.safetensors")
    again = load(path).eval()
    assert again.config["cloth_film"] and again.forward_model.film is not None
    with torch.no_grad():
        torch.testing.assert_close(again.forward_batch(batch), filmed)


@pytest.mark.parametrize(
    ("model", "message"),
    [
        ({"cloth_film": True}, "cloth_film reads the cloth reader's numbers"),
        ({"cloth_reader": True, "cloth_gain": 0.0}, "cloth_gain must be a finite number > 0, got 0.0"),
        ({"cloth_reader": True, "cloth_gain": float("nan")}, "cloth_gain must be a finite number > 0"),
        ({"cloth_gain": 10.0}, "needs cloth_reader"),
    ],
)
def test_a_bad_cloth_gain_is_named(cloths: dict[str, Path], model: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        train(TrainConfig(data=str(cloths["train"]), out=str(cloths["dir"] / "never"), model=model))
    assert not (cloths["dir"] / "never").exists()


def test_training_with_a_reader_records_it_and_the_agent_plans_with_it(cloths: dict[str, Path]) -> None:
    from halffold.learn import ranking
    from halffold.learn.agents import AdaFold

    torch.set_num_threads(1)
    out = cloths["dir"] / "run"
    cfg = _tiny_reader_run(cloths, out, augment=Augment(noise=0.001))
    with pytest.raises(ValueError, match="no first frame"):  # refused before any training
        train(dataclasses.replace(cfg, rank_every=1, rank_steps=str(cloths["dir"] / "steps.npz")))
    assert not out.exists()
    record = train(cfg)
    assert record["cloth_reader"]["val_r2_elastic"] > 0.9 and record["cloth_reader"]["val_r2_bending"] > 0.9
    model = load(out / "model.safetensors")
    assert model.reader is not None and model.config["cloth_reader"]
    assert float(model.reader.weight.abs().sum()) > 0  # the fitted read-out travels with the weights

    env = gym.make("HalfFold-v0", config={"cloth": {**CLOTH, "elastic": 90.0, "bending": 25.0}})
    agent = AdaFold(env, model, candidates=4, horizon=2)
    obs, info = env.reset(seed=1)
    agent.reset(obs, info)
    env.step(agent.act(obs, info))
    read = agent._z[0, -2:].numpy() * 40.0 + 60.0  # the z it planned with holds this cloth
    np.testing.assert_allclose(read, [90.0, 25.0], atol=6.0)
    with pytest.raises(ValueError, match="cloth_reader"):
        AdaFold(gym.make("HalfFold-v0", obs_mode="camera", config={"cloth": CLOTH}), model)
    step = ranking.Step.__new__(ranking.Step)
    with pytest.raises(ValueError, match="first frame"):
        ranking.predict(model, step)


def test_without_g_psi_the_cloth_is_all_of_z(cloths: dict[str, Path]) -> None:
    from halffold.learn.agents import AdaFold

    torch.set_num_threads(1)
    out = cloths["dir"] / "cloth-z"
    train(_tiny_reader_run(cloths, out, adaptation=False))
    model = load(out / "model.safetensors")
    assert model.adaptation is None and model.reader is not None
    w = Windows(Trajectories.load(cloths["val"]), 2, 3)
    traj = w.index[:, 0]
    rows = np.flatnonzero(traj == traj[0])[:2]  # two windows of one episode, one of another cloth
    rows = np.append(rows, np.flatnonzero(traj != traj[0])[0])
    batch = to_tensors(w.sample(rows), "cpu")
    with torch.no_grad():
        z = model.encode_batch(batch)
        own = model.forward_batch(batch)
        told = model.unroll(batch["points"], batch["gripper"], batch["action"], z.flip(0), Graph.from_batch(batch))
    assert z.shape == (3, 2)
    torch.testing.assert_close(z[0], z[1])  # the same cloth, whatever the fold's state
    assert not torch.allclose(z[0], z[2])
    assert not torch.allclose(own[2], told[2])  # f_θ sees the cloth it is told

    env = gym.make("HalfFold-v0", config={"cloth": {**CLOTH, "elastic": 90.0, "bending": 25.0}})
    agent = AdaFold(env, model, candidates=4, horizon=2)
    obs, info = env.reset(seed=1)
    agent.reset(obs, info)
    env.step(agent.act(obs, info))
    np.testing.assert_allclose(agent._z[0].numpy() * 40.0 + 60.0, [90.0, 25.0], atol=6.0)
