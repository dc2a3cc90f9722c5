"""The cloth loss: a linear head reads the cloth's (elastic, bending) from z, and its error trains
the adaptation module only, so that z must carry the cloth."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")

from conftest import TINY, tiny_model  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402
from halffold.learn.agents import AdaFold  # noqa: E402
from halffold.learn.model import load, save  # noqa: E402
from halffold.learn.train import CLOTH_CENTRE, CLOTH_SCALE, Terms, TrainConfig, _loss, to_tensors, train  # noqa: E402

CLOTH = {"resolution": 9}


@pytest.fixture(scope="module")
def cloths(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cloths")
    collect(d / "train.h5", 4, seed=0, cloth=CLOTH, randomize=True, progress=False)
    collect(d / "val.h5", 2, seed=500, cloth=CLOTH, randomize=True, progress=False)
    return {"train": d / "train.h5", "val": d / "val.h5", "dir": d}


def test_the_cloth_loss_trains_z_and_not_the_forward_model(cloths: dict[str, Path]) -> None:
    data = Trajectories.load(cloths["train"])
    assert len(set(data.elastic.tolist())) == 4  # four cloths
    w = Windows(data, 3, 3)
    batch = to_tensors(w.sample(np.arange(0, len(w), 3)), "cpu")
    assert torch.equal(batch["cloth"][:, 0], torch.as_tensor(data.elastic[w.index[::3, 0]], dtype=torch.float32))
    model = tiny_model(0, cloth_head=True)
    plain, _ = _loss(model, batch)
    both, _ = _loss(model, batch, terms=Terms(cloth=2.0))
    with torch.no_grad():
        z = model.encode_batch(batch)
        truth = (batch["cloth"] - CLOTH_CENTRE) / CLOTH_SCALE
        head = ((model.cloth_head(z) - truth) ** 2).mean()
    assert float((both - plain).detach()) == pytest.approx(2.0 * float(head), rel=1e-5)
    grads = []
    for loss in (plain, both):
        model.zero_grad()
        loss.backward()
        grads.append({n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None})
    # the forward model gets the same gradient with or without the cloth term; z's module does not
    forward = [n for n in grads[0] if n.startswith("forward_model.")]
    assert forward and all(torch.allclose(grads[0][n], grads[1][n], rtol=1e-5, atol=1e-9) for n in forward)
    adaptation = [n for n in grads[0] if n.startswith("adaptation.")]
    assert any(not torch.allclose(grads[0][n], grads[1][n], rtol=1e-3, atol=1e-7) for n in adaptation)
    assert "cloth_head.weight" in grads[1] and "cloth_head.weight" not in grads[0]


def test_training_with_the_cloth_loss_keeps_the_head(cloths: dict[str, Path]) -> None:
    torch.set_num_threads(1)
    cfg = TrainConfig(
        data=str(cloths["train"]),
        val_data=str(cloths["val"]),
        out=str(cloths["dir"] / "run"),
        epochs=2,
        samples_per_epoch=16,
        batch=8,
        threads=1,
        progress=False,
        model=dict(TINY),
        cloth_loss=1.0,
    )
    train(cfg)
    model = load(cloths["dir"] / "run" / "model.safetensors")
    assert model.config["cloth_head"] and model.cloth_head is not None
    with pytest.raises(ValueError, match="adaptation"):
        train(TrainConfig(**{**cfg.__dict__, "adaptation": False}))
    with pytest.raises(ValueError, match="cloth_loss must be"):
        train(TrainConfig(**{**cfg.__dict__, "cloth_loss": float("nan")}))


def test_motion_features_add_to_z_and_start_from_the_same_z(cloths: dict[str, Path]) -> None:
    w = Windows(Trajectories.load(cloths["train"]), 3, 3)
    batch = to_tensors(w.sample(np.arange(0, len(w), 2)), "cpu")
    model = tiny_model(0)
    with torch.no_grad():
        before = model.encode_batch(batch)
        model.add_motion()  # zero weights: the same z
        np.testing.assert_allclose(model.encode_batch(batch).numpy(), before.numpy(), rtol=1e-6, atol=1e-7)
        model.adaptation.sa1.first_feat.weight[:, -3:].normal_()
        moved = model.encode_batch(batch)
        # the motion features see the order of the points across frames: shuffling the earlier
        # frames' points (the same shapes) changes z, where a model without them would not notice
        shuffled = dict(batch)
        perm = torch.randperm(batch["hist_points"].shape[2], generator=torch.Generator().manual_seed(0))
        shuffled["hist_points"] = batch["hist_points"].clone()
        shuffled["hist_points"][:, :-1] = batch["hist_points"][:, :-1, perm]
        assert not torch.allclose(model.encode_batch(shuffled), moved, atol=1e-4)
    assert model.config["z_motion"]
    path, _ = save(model, cloths["dir"] / "motion.safetensors")
    again = load(path)
    with torch.no_grad():
        np.testing.assert_array_equal(again.encode_batch(batch).numpy(), moved.numpy())
    env = gym.make("HalfFold-v0", cloth=CLOTH, obs_mode="camera")
    with pytest.raises(ValueError, match="z_motion"):
        AdaFold(env, again)
