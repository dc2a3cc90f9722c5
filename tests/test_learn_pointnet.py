"""PointNet++ building blocks against brute-force references; model shapes, gradients and
checkpoints."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from halffold.learn.model import AdaFoldModel, load, model_config, save  # noqa: E402
from halffold.nn import pointnet as pn  # noqa: E402

torch.set_num_threads(1)


def _cloud(seed: int, b: int = 2, n: int = 60) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, n, 3, generator=g) * torch.tensor([0.2, 0.1, 0.05])


def _fps_brute(p: np.ndarray, m: int) -> list[int]:
    c = p.mean(0)
    d0 = ((p - c) ** 2).sum(1)
    idx = [int(np.flatnonzero(d0 == d0.max())[0])]
    dist = np.full(len(p), np.inf)
    for _ in range(m - 1):
        dist = np.minimum(dist, ((p - p[idx[-1]]) ** 2).sum(1))
        idx.append(int(np.flatnonzero(dist == dist.max())[0]))
    return idx


def test_farthest_point_sample_matches_brute_force_and_is_deterministic() -> None:
    pos = _cloud(0)
    idx = pn.farthest_point_sample(pos, 17)
    for b in range(pos.shape[0]):
        assert idx[b].tolist() == _fps_brute(pos[b].double().numpy(), 17)
        assert len(set(idx[b].tolist())) == 17
    assert torch.equal(idx, pn.farthest_point_sample(pos.clone(), 17))


def test_farthest_point_sample_does_not_depend_on_the_other_samples() -> None:
    pos = _cloud(1, b=3)
    full = pn.farthest_point_sample(pos, 10)
    assert torch.equal(full[1], pn.farthest_point_sample(pos[1:2], 10)[0])


@pytest.mark.parametrize("radius", [0.02, 0.05, 1.0])
def test_ball_query_is_nearest_first_and_padded_with_the_nearest(radius: float) -> None:
    pos = _cloud(2)
    centres_idx = pn.farthest_point_sample(pos, 8)
    centres = pn.gather(pos, centres_idx)
    k = 6
    got = pn.ball_query(pos, centres, radius, k)
    p = pos.double().numpy()
    for b in range(pos.shape[0]):
        for m in range(centres.shape[1]):
            c = p[b, centres_idx[b, m]]
            d = ((p[b] - c) ** 2).sum(1)
            inside = [i for i in np.argsort(d, kind="stable") if d[i] <= radius * radius][:k]
            want = inside + [inside[0]] * (k - len(inside))
            assert want[0] == int(centres_idx[b, m])
            # equal distances (never for random floats) could swap; compare the distances too
            assert got[b, m].tolist() == want, (got[b, m].tolist(), want)


def test_knn_interpolate_matches_brute_force_and_is_exact_on_the_coarse_points() -> None:
    fine = _cloud(3, b=1, n=40)
    coarse_idx = pn.farthest_point_sample(fine, 10)
    coarse = pn.gather(fine, coarse_idx)
    feat = torch.randn(1, 10, 4, generator=torch.Generator().manual_seed(0))
    out = pn.knn_interpolate(feat, coarse, fine, 3)
    c, f, q = coarse[0].double().numpy(), feat[0].double().numpy(), fine[0].double().numpy()
    for i in range(len(q)):
        d = ((c - q[i]) ** 2).sum(1)
        nn3 = np.argsort(d)[:3]
        w = 1.0 / np.maximum(d[nn3], 1e-16)
        want = (f[nn3] * w[:, None]).sum(0) / w.sum()
        np.testing.assert_allclose(out[0, i].numpy(), want, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(out[0, coarse_idx[0]].numpy(), feat[0].numpy(), rtol=1e-5, atol=1e-6)


def test_set_abstraction_is_the_max_over_the_ball() -> None:
    torch.manual_seed(0)
    sa = pn.SetAbstraction(0.25, 0.05, 8, 2, [5, 4])
    pos, feat = _cloud(4, b=1, n=32), torch.randn(1, 32, 2)
    cpos, out, centres = sa(pos, feat)
    nb = pn.ball_query(pos, cpos, 0.05, 8)[0]
    for m in range(cpos.shape[1]):
        rows = []
        for j in set(nb[m].tolist()):
            x = torch.cat([(pos[0, j] - cpos[0, m]) / 0.05, feat[0, j]])
            h = torch.relu(sa.first_pos(x[:3]) + sa.first_feat(x[3:]))
            rows.append(sa.rest(h))
        torch.testing.assert_close(out[0, m], torch.stack(rows).amax(0), rtol=1e-5, atol=1e-6)


def _assert_fused_trains_as_eager(
    run: Callable[[bool], tuple[torch.Tensor, list[torch.Tensor]]], grad_atol: float
) -> None:
    """``run(fused)`` -> (output, gradients): the kernel's equal eager torch's to rounding (every
    gradient nonzero), and a second fused run gives the same bits."""
    eager, eager_grads = run(False)
    fused, fused_grads = run(True)
    torch.testing.assert_close(fused, eager, rtol=1e-5, atol=1e-6)
    for a, b in zip(fused_grads, eager_grads, strict=True):
        assert b.abs().sum() > 0
        torch.testing.assert_close(a, b, rtol=1e-4, atol=grad_atol)
    again, again_grads = run(True)
    assert torch.equal(again, fused) and all(torch.equal(a, b) for a, b in zip(again_grads, fused_grads))


@pytest.mark.parametrize(
    ("shared", "dims"),
    # any widths (matrix products), and the small size's two (the kernel's fixed-width paths)
    [(False, [6, 5, 7]), (True, [6, 5, 7]), (False, [16, 16, 32]), (True, [32, 32, 64])],
)
def test_the_fused_kernel_trains_what_eager_torch_does(shared: bool, dims: list[int]) -> None:
    """Training on a CPU runs a set abstraction's MLP and ball max in one Rust kernel: the same
    outputs and gradients (to rounding) as eager torch, the same bits on every run, and
    planning (no gradient) never takes it."""
    torch.manual_seed(0)
    sa = pn.SetAbstraction(0.25, 0.03, 8, 2, dims)  # a small radius: balls padded with duplicates
    pos, feat = _cloud(6, b=3, n=40), torch.randn(3, 40, 2, requires_grad=True)
    graph_pos = pos[:1] if shared else pos  # shared: one graph (batch 1) for all three samples
    centres = pn.farthest_point_sample(graph_pos, 10)
    nb = pn.ball_query(graph_pos, pn.gather(graph_pos, centres), 0.03, 8)
    centres = centres.expand(3, -1)
    assert (nb == nb[..., :1]).sum() > nb[..., :1].numel()  # some balls hold the centre twice
    weights = torch.randn(3, 10, dims[-1])

    def run(fused: bool) -> tuple[torch.Tensor, list[torch.Tensor]]:
        sa.fused = fused
        sa.zero_grad()
        feat.grad = None
        _, out, _ = sa(pos, feat, centres, neighbours=nb)
        (out * weights).sum().backward()
        grads = [p.grad.clone() for p in sa.parameters()] + [feat.grad.clone()]
        return out.detach(), grads

    assert pn.BallMlp.applies(feat, nb, sa.rest)
    assert not pn.BallMlp.applies(feat, torch.zeros(1, 10, 257, dtype=torch.long), sa.rest)  # eager beyond a byte
    assert not pn.BallMlp.applies(feat.detach(), nb, sa.rest)  # no gradient: planning
    _assert_fused_trains_as_eager(run, grad_atol=1e-5)
    with torch.no_grad():  # planning: eager torch whatever the flag, bit for bit
        sa.fused = True
        planned = sa(pos, feat, centres, neighbours=nb)[1]
        sa.fused = False
        assert torch.equal(planned, sa(pos, feat, centres, neighbours=nb)[1])


@pytest.mark.parametrize("dims", [[6, 5, 7], [16, 16, 32]])
def test_the_fused_kernel_lets_a_nan_through(dims: list[int]) -> None:
    """A NaN in training comes out as a NaN, as it does from eager torch, never as a silent zero."""
    torch.manual_seed(0)
    sa = pn.SetAbstraction(0.25, 0.05, 8, 2, dims)
    pos, feat = _cloud(7, b=2, n=40), torch.randn(2, 40, 2, requires_grad=True)
    bad = feat.clone()
    bad[0, :, 0] = float("nan")
    for fused in (False, True):
        sa.fused = fused
        out = sa(pos, bad)[1]
        assert torch.isnan(out[0]).all() and torch.isfinite(out[1]).all(), fused


def test_the_fused_kernel_names_bad_input() -> None:
    from halffold import _core

    f, c = np.zeros((1, 5, 2), np.float32), np.zeros((1, 2, 2), np.float32)
    w1, b1, w2, b2 = (
        np.zeros((3, 2), np.float32),
        np.zeros(3, np.float32),
        np.zeros((4, 3), np.float32),
        np.zeros(4, np.float32),
    )
    nb = np.array([[[0, 1], [2, 5]]], np.int64)
    with pytest.raises(ValueError, match=r"neighbour index 5 outside \[0, 5\)"):
        _core.ball_mlp_forward(f, c, nb, w1, b1, w2, b2)
    with pytest.raises(ValueError, match="shapes do not match"):
        _core.ball_mlp_forward(f, c, nb, np.zeros((3, 3), np.float32), b1, w2, b2)
    nb[0, 1, 1] = 4
    y, arg = _core.ball_mlp_forward(f, c, nb, w1, b1, w2, b2)
    assert y.shape == arg.shape == (1, 2, 4)
    with pytest.raises(ValueError, match="from forward"):
        _core.ball_mlp_backward(f, c, nb, w1, b1, w2, b2, arg[:, :1].copy(), y)


@pytest.mark.parametrize("shared", [False, True])
def test_the_interpolation_kernel_trains_what_eager_torch_does(shared: bool) -> None:
    """Feature propagation's interpolation runs in one Rust kernel in training on a CPU: the
    same values and gradients (features and both clouds' positions) as eager torch to rounding,
    the same bits on every run, and planning (no gradient) never takes it."""
    coarse, fine = _cloud(8, b=3, n=12), _cloud(9, b=3, n=40)
    graph = pn.knn(coarse[:1] if shared else coarse, fine[:1] if shared else fine, 3)[1]
    feat = torch.randn(3, 12, 11, generator=torch.Generator().manual_seed(1))  # 11: the kernel's lanes and tail
    weights = torch.randn(3, 40, 11, generator=torch.Generator().manual_seed(2))

    def run(fused: bool) -> tuple[torch.Tensor, list[torch.Tensor]]:
        leaves = [t.detach().clone().requires_grad_() for t in (feat, coarse, fine)]
        out = pn.knn_interpolate(*leaves, 3, graph, fused=fused)
        (out * weights).sum().backward()
        return out.detach(), [t.grad for t in leaves if t.grad is not None]

    assert pn.Interpolate.applies(feat.clone().requires_grad_(), coarse)
    assert not pn.Interpolate.applies(feat.detach(), coarse)  # no gradient: planning
    _assert_fused_trains_as_eager(run, grad_atol=1e-4)
    with torch.no_grad():  # planning: eager torch whatever the flag, bit for bit
        planned = pn.knn_interpolate(feat, coarse, fine, 3, graph, fused=True)
        assert torch.equal(planned, pn.knn_interpolate(feat, coarse, fine, 3, graph, fused=False))


def test_the_interpolation_kernel_lets_a_nan_through_and_names_bad_input() -> None:
    from halffold import _core

    feat = torch.randn(2, 5, 4, requires_grad=True)
    bad = feat.clone()
    bad[0, 2, 1] = float("nan")
    idx = torch.tensor([[[0, 2, 4]] * 3, [[1, 1, 3]] * 3])
    w = torch.full((2, 3, 3), 1 / 3)
    out = pn.Interpolate.apply(bad, idx, w)
    assert torch.isnan(out[0, :, 1]).all() and torch.isfinite(out[1]).all()
    f, i, ww = feat.detach().numpy(), idx.numpy().copy(), w.numpy()
    i[1, 0, 2] = 5
    with pytest.raises(ValueError, match=r"neighbour index 5 outside \[0, 5\)"):
        _core.interpolate_forward(f, i, ww)
    with pytest.raises(ValueError, match="shapes do not match"):
        _core.interpolate_forward(f, idx.numpy(), ww[:, :2].copy())
    with pytest.raises(ValueError, match="gy is"):
        _core.interpolate_backward(f, idx.numpy(), ww, np.zeros((2, 3, 5), np.float32))


def test_the_global_abstraction_is_the_max_of_its_mlp() -> None:
    """Its max is taken before the last ReLU (one pass less): exactly the max after it."""
    torch.manual_seed(0)
    ga = pn.GlobalAbstraction(4, [6, 5])
    pos, feat = _cloud(10, b=2, n=30), torch.randn(2, 30, 4)
    want = ga.net(torch.cat([feat, pos * ga.scale], dim=-1)).amax(dim=1)
    assert torch.equal(ga(pos, feat), want)


def _tiny() -> AdaFoldModel:
    torch.manual_seed(0)
    return AdaFoldModel(
        model_config(
            "small",
            sa1=[8, 8],
            sa2=[8, 8],
            **{"global": [16]},
            fp3=[8],
            fp2=[8],
            fp1=[8],
            head=[8],
            rnn=8,
            z_mlp=8,
            z_dim=4,
            k=8,
        )
    )


def test_model_shapes_and_gradients() -> None:
    model = _tiny()
    b, p = 3, 40
    hist = _cloud(5, b=b * 4, n=p).reshape(b, 4, p, 3)
    out = model(
        hist, torch.zeros(b, 4, 3), torch.zeros(b, 4, 3), hist[:, -1], torch.zeros(b, 4, 3), torch.randn(b, 3, 3) * 0.03
    )
    assert out.shape == (b, 3, p, 3)
    out.square().mean().backward()
    for name, param in model.named_parameters():
        assert param.grad is not None and torch.isfinite(param.grad).all(), name
    assert any(param.grad.abs().sum() > 0 for param in model.adaptation.parameters())


def test_predict_candidates_matches_one_by_one_steps() -> None:
    model = _tiny().eval()
    pos = _cloud(6, b=1, n=30)[0]
    g = torch.tensor([0.0, 0.05, 0.02])
    actions = torch.randn(4, 3, 3) * 0.02
    paths = g + actions.cumsum(1)
    lengths = torch.tensor([3, 2, 3, 1])
    z = torch.randn(1, 4)
    out = model.predict_candidates(pos, g, actions, paths, lengths, z)
    assert out.shape == (4, 3, 30, 3)
    with torch.no_grad():
        cent = model.forward_model.graph(pos.unsqueeze(0))
        x, gg = pos.unsqueeze(0), g.unsqueeze(0)
        for step in range(2):
            x = model.step(x, gg, actions[1:2, step], z, cent)
            gg = paths[1:2, step]
        torch.testing.assert_close(out[1, 1], x[0], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(out[1, 2], out[1, 1])  # padded step repeats
    torch.testing.assert_close(out[3, 2], out[3, 0])


def test_checkpoint_round_trip_gives_identical_predictions(tmp_path) -> None:  # type: ignore[no-untyped-def]
    model = _tiny().eval()
    path, cfg = save(model, tmp_path / "m.safetensors", extra={"note": "test"})
    again = load(path)
    pos = _cloud(7, b=2, n=30)
    args = (pos, torch.zeros(2, 3), torch.full((2, 3), 0.01), torch.ones(2, 4))
    with torch.no_grad():
        assert torch.equal(model.step(*args), again.step(*args))
    assert again.config == model.config
    cfg.unlink()  # the config also travels inside the safetensors metadata
    with torch.no_grad():
        assert torch.equal(model.step(*args), load(path).step(*args))


@pytest.mark.parametrize("size", ["small", "paper"])
def test_sizes_build(size: str) -> None:
    model = AdaFoldModel(size=size)
    n = sum(p.numel() for p in model.parameters())
    assert (n < 200_000) if size == "small" else (n > 1_000_000)
