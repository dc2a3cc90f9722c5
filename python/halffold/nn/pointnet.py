"""PointNet++ (Qi et al. 2017) in plain torch: no CUDA-only extension, no torch_geometric, the
same results on a CPU and a GPU, and the same results on every run.

Batches are dense: ``pos`` (B, N, 3), features (B, N, C). Unlike the reference code's PyG ops,
every choice is deterministic:

- :func:`farthest_point_sample` starts from the point farthest from the cloud's centroid (ties:
  the lowest index), not from a random point;
- :func:`ball_query` returns the ``k`` nearest points within the radius, nearest first (the
  centre itself comes first), padded with the nearest one where fewer lie within the radius, so
  that a max over neighbours is the max over the ball;
- :func:`knn_interpolate` is PyG's inverse-squared-distance interpolation over the ``k``
  nearest coarse points.

The first layer of a set abstraction's MLP is linear in [x_j - x_i, f_j], so it is applied to
the N points once and gathered (k times fewer multiplications than on every neighbour). In
training on a CPU, the rest of a two-layer MLP and the max over the ball run in one fused kernel
(:class:`BallMlp`, Rust): the same function, its sums in another order; so does feature
propagation's weighted sum over the nearest coarse points (:class:`Interpolate`). Planning (no
gradient) runs in eager torch.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

__all__ = [
    "BallMlp",
    "Interpolate",
    "gather",
    "farthest_point_sample",
    "ball_query",
    "knn",
    "knn_interpolate",
    "mlp",
    "SetAbstraction",
    "GlobalAbstraction",
    "FeaturePropagation",
]


def gather(x: Tensor, idx: Tensor) -> Tensor:
    """``x`` (B, N, C) gathered at ``idx`` (B, ...) of indices into N: (B, ..., C). An ``idx``
    of batch size 1 is shared by all B samples."""
    b, n = x.shape[0], x.shape[1]
    if idx.shape[0] == 1 and b > 1:
        return x[:, idx[0]]
    # Rows of the flattened (B * N, C): on a CPU its backward (an index_put) is about twice
    # as fast as torch.gather's (a scatter_add); the values are the same.
    flat = (idx.reshape(b, -1) + n * torch.arange(b, device=idx.device).unsqueeze(1)).reshape(-1)
    return x.reshape(b * n, -1)[flat].reshape(*idx.shape, x.shape[-1])


@torch.no_grad()
def farthest_point_sample(pos: Tensor, m: int) -> Tensor:
    """Indices (B, m) of ``m`` points of ``pos`` (B, N, 3) by farthest point sampling, starting
    from the point farthest from the centroid; ties go to the lowest index."""
    b, n, _ = pos.shape
    m = int(min(max(m, 1), n))
    p = pos.detach()
    centroid = p.mean(dim=1, keepdim=True)
    first = ((p - centroid) ** 2).sum(-1).argmax(dim=1)
    idx = torch.empty(b, m, dtype=torch.long, device=pos.device)
    idx[:, 0] = first
    dist = torch.full((b, n), float("inf"), dtype=p.dtype, device=pos.device)
    rows = torch.arange(b, device=pos.device)
    last = first
    for i in range(1, m):
        d = ((p - p[rows, last].unsqueeze(1)) ** 2).sum(-1)
        dist = torch.minimum(dist, d)
        last = dist.argmax(dim=1)
        idx[:, i] = last
    return idx


def _sqdist(a: Tensor, b: Tensor) -> Tensor:
    """Squared distances (B, M, N) between ``a`` (B, M, 3) and ``b`` (B, N, 3), as
    |a|² + |b|² - 2 a·b (one matrix product; clamped at 0)."""
    d = (a * a).sum(-1).unsqueeze(2) + (b * b).sum(-1).unsqueeze(1) - 2.0 * torch.bmm(a, b.transpose(1, 2))
    return d.clamp_min_(0.0)


@torch.no_grad()
def ball_query(pos: Tensor, centres: Tensor, radius: float, k: int) -> Tensor:
    """Indices (B, M, k) into ``pos`` (B, N, 3) of the ``k`` points nearest to each of
    ``centres`` (B, M, 3) within ``radius``, nearest first; where fewer lie within the radius
    the row is padded with the nearest one."""
    k = int(min(k, pos.shape[1]))
    d = _sqdist(centres.detach(), pos.detach())
    d = d.masked_fill(d > radius * radius, float("inf"))
    val, idx = torch.topk(d, k, dim=-1, largest=False, sorted=True)
    return torch.where(torch.isinf(val), idx[..., :1], idx)


@torch.no_grad()
def knn(pos: Tensor, queries: Tensor, k: int) -> tuple[Tensor, Tensor]:
    """The ``k`` nearest points of ``pos`` (B, N, 3) to each of ``queries`` (B, M, 3):
    (squared distances, indices), both (B, M, k), nearest first."""
    k = int(min(k, pos.shape[1]))
    d = _sqdist(queries.detach(), pos.detach())
    val, idx = torch.topk(d, k, dim=-1, largest=False, sorted=True)
    return val, idx


def knn_interpolate(
    feat: Tensor, pos: Tensor, queries: Tensor, k: int, idx: Tensor | None = None, fused: bool = True
) -> Tensor:
    """Features (B, M, C) at ``queries`` (B, M, 3): the inverse-squared-distance weighted mean
    of ``feat`` (B, N, C) at the ``k`` nearest points of ``pos`` (B, N, 3) (PyG's
    ``knn_interpolate``). ``idx`` (B or 1, M, k): neighbours found earlier (the weights are
    recomputed from the current positions). ``fused``: in training on a CPU, the weighted sum
    runs in one kernel (:class:`Interpolate`) where it applies."""
    if idx is None:
        d2, idx = knn(pos, queries, k)
    else:
        d2 = ((gather(pos, idx) - queries.unsqueeze(2)) ** 2).sum(-1)
    w = 1.0 / d2.clamp_min(1e-16)
    w = w / w.sum(-1, keepdim=True)
    if fused and Interpolate.applies(feat, w):
        return Interpolate.apply(feat, idx, w)
    return (gather(feat, idx) * w.unsqueeze(-1)).sum(-2)


class Interpolate(torch.autograd.Function):
    """``sum_j w[..., j] feat[idx[..., j]]`` forward and backward in one Rust kernel
    (``halffold._core.interpolate_*``; CPU, float32): ``feat`` (B, N, C), ``idx`` (B or 1, M, k),
    ``w`` (B, M, k) -> (B, M, C). Eager torch gathers the (B, M, k, C) neighbour features, and its
    backward two more tensors of that size before scattering them; the kernel reads each
    neighbour's row once. The values equal eager torch's to rounding, every run the same bits."""

    @staticmethod
    def forward(ctx: Any, feat: Tensor, idx: Tensor, w: Tensor) -> Tensor:  # type: ignore[override]
        from halffold import _core

        arrays = [t.detach().contiguous() for t in (feat, idx.long(), w)]
        ctx.save_for_backward(*arrays)
        return torch.from_numpy(_core.interpolate_forward(*(t.numpy() for t in arrays)))

    @staticmethod
    def backward(ctx: Any, gy: Tensor) -> tuple[Tensor | None, ...]:  # type: ignore[override]
        from halffold import _core

        dfeat, dw = _core.interpolate_backward(*(t.numpy() for t in (*ctx.saved_tensors, gy.contiguous())))
        return torch.from_numpy(dfeat), None, torch.from_numpy(dw)

    @staticmethod
    def applies(feat: Tensor, w: Tensor) -> bool:
        """Whether the interpolation runs in the kernel (:func:`_trains_on_cpu`)."""
        return _trains_on_cpu(feat, w)


def _trains_on_cpu(*inputs: Tensor) -> bool:
    """Whether a fused kernel takes ``inputs``: training (a gradient is wanted of one of them),
    all on a CPU in float32. Planning (no gradient) keeps eager torch, so its results never
    change."""
    return (
        any(t.requires_grad for t in inputs)
        and all(t.device.type == "cpu" for t in inputs)
        and all(t.dtype == torch.float32 for t in inputs)
    )


def mlp(dims: Sequence[int], last_relu: bool = True) -> nn.Sequential:
    """Linear layers ``dims[0] -> dims[1] -> ...`` with ReLU between (and after the last one
    when ``last_relu``)."""
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def _max(h: Tensor, dim: int) -> Tensor:
    """The max of ``h`` along ``dim`` (a ball's neighbours, or all points). In training ``max``
    (with its indices) rather than ``amax``: the same values, and its backward routes each
    gradient to one element instead of comparing the whole tensor with the max (the balls'
    padded duplicates are the same point, so the gradient reaching the points is the same; ties
    after a ReLU are zeros, which pass no gradient either way)."""
    return h.max(dim=dim).values if h.requires_grad else h.amax(dim=dim)


def _mlp_max(net: nn.Module, h: Tensor, dim: int) -> Tensor:
    """``net(h)``'s max along ``dim``. Where ``net`` ends in a ReLU the max is taken before it
    (they commute, exactly): one pass less over the tensor."""
    if isinstance(net, nn.Sequential) and len(net) and isinstance(net[-1], nn.ReLU):
        return torch.relu(_max(net[:-1](h), dim))
    return _max(net(h), dim)


class BallMlp(torch.autograd.Function):
    """``max_j W2 relu(W1 relu(f[nb_j] + c) + b1) + b2`` over each ball, forward and backward in
    one Rust kernel (``halffold._core.ball_mlp_*``; CPU, float32): ``f`` (B, N, d0), ``c`` (B, M,
    d0), ``nb`` (B or 1, M, k) -> (B, M, d2). Eager torch keeps the (B, M, k, ·) tensors of every
    neighbour in memory; the kernel takes one sample's balls at a time through both layers in the
    cache, and routes each channel's gradient to its one neighbour (ties: the first, as ``max``).
    The values equal eager torch's to rounding, and every run gives the same bits."""

    @staticmethod
    def forward(  # type: ignore[override]
        ctx: Any, f: Tensor, c: Tensor, nb: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor
    ) -> Tensor:
        from halffold import _core

        arrays = [t.detach().contiguous() for t in (f, c, nb.long(), w1, b1, w2, b2)]
        y, arg = _core.ball_mlp_forward(*(t.numpy() for t in arrays))
        ctx.save_for_backward(*arrays, torch.from_numpy(arg))
        return torch.from_numpy(y)

    @staticmethod
    def backward(ctx: Any, gy: Tensor) -> tuple[Tensor | None, ...]:  # type: ignore[override]
        from halffold import _core

        *arrays, arg = ctx.saved_tensors
        grads = _core.ball_mlp_backward(*(t.numpy() for t in (*arrays, arg, gy.contiguous())))
        df, dc, dw1, db1, dw2, db2 = (torch.from_numpy(g) for g in grads)
        return df, dc, None, dw1, db1, dw2, db2

    @staticmethod
    def applies(f: Tensor, nb: Tensor, rest: nn.Module) -> bool:
        """Whether a set abstraction's ``rest`` after first-layer features ``f`` can run fused on
        balls ``nb``: training on a CPU in float32 (:func:`_trains_on_cpu`), at most 256 neighbours
        (the kernel keeps each max's neighbour in a byte), ``rest`` = Linear, ReLU, Linear, ReLU."""
        return (
            _trains_on_cpu(f)
            and nb.shape[-1] <= 256
            and isinstance(rest, nn.Sequential)
            and [type(m) for m in rest] == [nn.Linear, nn.ReLU, nn.Linear, nn.ReLU]
        )


class SetAbstraction(nn.Module):
    """PointNet++ set abstraction: ``ratio`` of the points by farthest point sampling, a ball of
    ``radius`` with at most ``k`` neighbours around each, ``h([x_j - x_i] / radius, f_j)`` max
    over the ball. ``dims`` are the MLP's widths after its input (``in_features + 3``)."""

    def __init__(self, ratio: float, radius: float, k: int, in_features: int, dims: Sequence[int]) -> None:
        super().__init__()
        self.ratio, self.radius, self.k = float(ratio), float(radius), int(k)
        self.first_pos = nn.Linear(3, dims[0])
        self.first_feat = nn.Linear(in_features, dims[0], bias=False)
        self.rest = mlp([dims[0], *dims[1:]]) if len(dims) > 1 else nn.Identity()
        self.out_features = int(dims[-1])
        #: Training on a CPU runs the MLP after the first layer and the ball's max in one kernel
        #: (:class:`BallMlp`) where it applies; False: eager torch always.
        self.fused = True

    def num_centres(self, n: int) -> int:
        return max(1, int(round(self.ratio * n)))

    def forward(
        self,
        pos: Tensor,
        feat: Tensor,
        centres: Tensor | None = None,
        feat_bias: Tensor | None = None,
        neighbours: Tensor | None = None,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """``pos`` (B, N, 3), ``feat`` (B, N, C), optional precomputed ``centres`` indices (B or
        1, M), a per-sample term ``feat_bias`` (B, dims[0]) of the first layer (features shared
        by all points) and precomputed ``neighbours`` (B or 1, M, k) (a ball query made earlier
        on the same tracked points). Returns (centre positions (B, M, 3), features (B, M, out),
        centres)."""
        if centres is None:
            centres = farthest_point_sample(pos, self.num_centres(pos.shape[1]))
        cpos = gather(pos, centres)
        nb = ball_query(pos, cpos, self.radius, self.k) if neighbours is None else neighbours  # (B, M, k)
        # first_pos((x_j - x_i) / r) = W x_j / r - W x_i / r + b: per point, then gathered.
        w = self.first_pos.weight.t() / self.radius
        f = self.first_feat(feat) + pos @ w  # (B, N, d0)
        c = self.first_pos.bias - cpos @ w  # (B, M, d0)
        if feat_bias is not None:
            c = c + feat_bias.unsqueeze(1)
        if self.fused and BallMlp.applies(f, nb, self.rest):
            assert isinstance(self.rest, nn.Sequential)
            first, second = self.rest[0], self.rest[2]
            y = BallMlp.apply(f, c, nb, first.weight, first.bias, second.weight, second.bias)
            return cpos, torch.relu(y), centres
        return cpos, _mlp_max(self.rest, torch.relu(gather(f, nb) + c.unsqueeze(2)), 2), centres


class GlobalAbstraction(nn.Module):
    """The global set abstraction: ``h([x_j * scale], f_j)`` max over all points."""

    def __init__(self, in_features: int, dims: Sequence[int], scale: float = 10.0) -> None:
        super().__init__()
        self.scale = float(scale)
        self.net = mlp([in_features + 3, *dims])
        self.out_features = int(dims[-1])

    def forward(self, pos: Tensor, feat: Tensor) -> Tensor:
        return _mlp_max(self.net, torch.cat([feat, pos * self.scale], dim=-1), 1)


class FeaturePropagation(nn.Module):
    """PointNet++ feature propagation: features of the coarse level interpolated (``k``
    nearest) onto the fine level, concatenated with its skip features, then an MLP."""

    def __init__(self, k: int, in_features: int, skip_features: int, dims: Sequence[int]) -> None:
        super().__init__()
        self.k = int(k)
        self.net = mlp([in_features + skip_features, *dims])
        self.out_features = int(dims[-1])
        #: Training on a CPU interpolates in one kernel (:class:`Interpolate`); False: eager torch.
        self.fused = True

    def forward(
        self,
        feat: Tensor,
        pos: Tensor,
        skip: Tensor,
        skip_pos: Tensor,
        idx: Tensor | None = None,
        shared: Tensor | None = None,
    ) -> Tensor:
        """Coarse ``feat`` (B, N, C) at ``pos`` (B, N, 3) onto ``skip_pos`` (B, M, 3) with its
        ``skip`` features; ``idx`` (B or 1, M, k): the coarse neighbours found earlier.
        ``shared`` (B, S): the last S skip features, the same for every point of a sample
        (passed once per sample instead of per point; the same result)."""
        first = self.net[0]
        assert isinstance(first, nn.Linear)
        c = feat.shape[-1]
        if pos.shape[1] == 1:  # one coarse point: its features reach every point
            h = (feat @ first.weight[:, :c].t()).expand(-1, skip_pos.shape[1], -1)
        else:
            h = knn_interpolate(feat, pos, skip_pos, self.k, idx, self.fused) @ first.weight[:, :c].t()
        s = skip.shape[-1]
        h = h + skip @ first.weight[:, c : c + s].t() + first.bias
        if shared is not None:
            h = h + (shared @ first.weight[:, c + s :].t()).unsqueeze(1)
        return self.net[1:](h)
