"""The training kernels of ``halffold.nn.pointnet`` against eager torch, forward and backward, at
the shapes a `small` training step gives them (batch 32 on one thread: g_ψ's 128 frames, f_θ's
interpolations):

    python bench/bench_kernels.py              # best of --repeats calls each, one torch thread

- the set abstractions' fused MLP and ball max (``BallMlp``): g_ψ's first (150 balls of 8 in 300
  points, widths 16-16-32) and second (38 balls of 8 in 150 points, 32-32-64) set abstraction;
- feature propagation's interpolation (``Interpolate``): 300 points from 150 coarse ones (32
  features) and 150 from 38 (64), three neighbours each, 32 samples.

Each row is the best of ``--repeats`` calls (a busy machine slows some calls, never speeds one
up). The inputs are random: the balls and neighbours are random indices, not a cloth's.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import torch


def best_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up: first-call allocations
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def ball_mlp(
    g: torch.Generator, b: int, n: int, m: int, k: int, dims: tuple[int, int, int], repeats: int
) -> dict[str, float]:
    """A set abstraction's fused MLP and ball max against eager torch's, B samples of N points, M balls of k."""
    from halffold.nn import pointnet as pn

    d0, d1, d2 = dims
    f = (torch.randn(b, n, d0, generator=g) * 0.5).requires_grad_()
    c = (torch.randn(b, m, d0, generator=g) * 0.5).requires_grad_()
    nb = torch.randint(0, n, (b, m, k), generator=g)
    first, second = torch.nn.Linear(d0, d1), torch.nn.Linear(d1, d2)

    def fused() -> torch.Tensor:
        return pn.BallMlp.apply(f, c, nb, first.weight, first.bias, second.weight, second.bias)

    def eager() -> torch.Tensor:
        h = torch.relu(pn.gather(f, nb) + c.unsqueeze(2))
        return second(torch.relu(first(h))).max(dim=2).values

    params = [f, c, first.weight, first.bias, second.weight, second.bias]
    return timings(fused, eager, params, torch.randn(b, m, d2, generator=g), repeats)


def interpolate(g: torch.Generator, b: int, n: int, m: int, ch: int, repeats: int) -> dict[str, float]:
    """The interpolation kernel against eager torch's: M points from N coarse ones of ``ch`` features."""
    from halffold.nn import pointnet as pn

    feat = torch.randn(b, n, ch, generator=g).requires_grad_()
    idx = torch.randint(0, n, (b, m, 3), generator=g)
    w = torch.rand(b, m, 3, generator=g).requires_grad_()

    def fused() -> torch.Tensor:
        return pn.Interpolate.apply(feat, idx, w)

    def eager() -> torch.Tensor:
        return (pn.gather(feat, idx) * w.unsqueeze(-1)).sum(-2)

    return timings(fused, eager, [feat, w], torch.randn(b, m, ch, generator=g), repeats)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=15)
    args = p.parse_args()

    torch.set_num_threads(1)
    g = torch.Generator().manual_seed(0)
    results = {
        "ball_mlp 128x150x8 16-16-32": ball_mlp(g, 128, 300, 150, 8, (16, 16, 32), args.repeats),
        "ball_mlp 128x38x8 32-32-64": ball_mlp(g, 128, 150, 38, 8, (32, 32, 64), args.repeats),
        "interpolate 32x300 from 150, 32 features": interpolate(g, 32, 150, 300, 32, args.repeats),
        "interpolate 32x150 from 38, 64 features": interpolate(g, 32, 38, 150, 64, args.repeats),
    }
    for name, r in results.items():
        print(
            f"{name}: forward {r['kernel_forward_ms']:.1f} ms (eager {r['eager_forward_ms']:.1f}), "
            f"backward {r['kernel_backward_ms']:.1f} ms (eager {r['eager_backward_ms']:.1f})"
        )
    print(json.dumps(results))


def timings(
    kernel: Callable[[], torch.Tensor],
    eager: Callable[[], torch.Tensor],
    inputs: list[torch.Tensor],
    gy: torch.Tensor,
    repeats: int,
) -> dict[str, float]:
    """Best forward and backward (the gradients of ``inputs``) times of ``kernel`` and ``eager``
    (the same function), in ms."""
    out: dict[str, float] = {}
    for name, fn in (("kernel", kernel), ("eager", eager)):
        out[f"{name}_forward_ms"] = best_ms(fn, repeats)
        y = fn()
        out[f"{name}_backward_ms"] = best_ms(lambda y=y: torch.autograd.grad(y, inputs, gy, retain_graph=True), repeats)
    return out


if __name__ == "__main__":
    main()
