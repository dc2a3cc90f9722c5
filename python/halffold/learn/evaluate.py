"""Accuracy of AdaFold's model on held-out trajectories, against two predictors that need no
learning: ``unchanged`` (the points stay where they are) and ``rigid`` (the points move rigidly
with the gripper). The model is also scored with z zeroed and with z shuffled across samples
(so each prediction gets another trajectory's, i.e. another cloth's, z). A model with a cloth
reader is also scored with the cloth alone shuffled (z's last two numbers from another sample,
g_ψ's own part kept) and with every cloth read as the randomisation range's centre: how much f_θ
uses the cloth it is given.

Each sample starts at frame t of a trajectory and predicts M steps autoregressively; the MSE
(m², mean over points and coordinates) and the Chamfer distance (m², mean squared distance to
the nearest point, both ways) are reported after the first and after the M-th step."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["chamfer", "accuracy"]


def chamfer(a: Any, b: Any) -> Any:
    """Symmetric Chamfer distance (B,) between clouds ``a`` and ``b`` (B, P, 3): the mean
    squared distance to the nearest point, averaged over both directions."""
    from halffold.nn.pointnet import _sqdist

    d = _sqdist(a, b)
    return 0.5 * (d.min(2).values.mean(1) + d.min(1).values.mean(1))


def accuracy(
    model: Any, windows: Any, *, batch: int = 64, seed: int = 0, device: str = "cpu"
) -> dict[str, dict[str, float]]:
    """{predictor: {"mse1", "mseM", "chamfer1", "chamferM"}} over all ``windows`` for
    ``unchanged``, ``rigid``, ``model``, ``model, z = 0`` and ``model, z shuffled`` (with a cloth
    reader also ``model, cloth shuffled`` and ``model, cloth at the centre``)."""
    import torch

    from halffold.learn.model import Graph
    from halffold.learn.train import to_tensors

    model.eval()
    n = len(windows)
    perm = np.random.default_rng(seed).permutation(n)
    sums: dict[str, np.ndarray] = {}
    zs: list[Any] = []
    with torch.no_grad():
        # First pass: every sample's z (to shuffle them across the whole set).
        for i in range(0, n, batch):
            t = to_tensors(windows.sample(np.arange(i, min(n, i + batch))), device)
            z = model.encode_batch(t)
            zs.append(z)
        z_all = torch.cat(zs) if zs and zs[0] is not None else None
        for i in range(0, n, batch):
            idx = np.arange(i, min(n, i + batch))
            t = to_tensors(windows.sample(idx), device)
            cur_c = Graph.from_batch(t)
            target, pos, grip = t["target"], t["points"], t["gripper"]
            m = target.shape[1]
            preds = {
                "unchanged": pos.unsqueeze(1).expand(-1, m, -1, -1),
                "rigid": pos.unsqueeze(1) + (grip[:, 1:] - grip[:, :1]).unsqueeze(2),
            }
            if z_all is not None:
                z = z_all[idx]
                preds["model"] = model.unroll(pos, grip, t["action"], z, cur_c)
                preds["model, z = 0"] = model.unroll(pos, grip, t["action"], torch.zeros_like(z), cur_c)
                preds["model, z shuffled"] = model.unroll(pos, grip, t["action"], z_all[perm[idx]], cur_c)
                if model.reader is not None:  # the reader's two numbers come last in z
                    other = torch.cat([z[:, :-2], z_all[perm[idx], -2:]], dim=1)
                    centre = torch.cat([z[:, :-2], torch.zeros_like(z[:, -2:])], dim=1)
                    preds["model, cloth shuffled"] = model.unroll(pos, grip, t["action"], other, cur_c)
                    preds["model, cloth at the centre"] = model.unroll(pos, grip, t["action"], centre, cur_c)
            else:
                preds["model"] = model.unroll(pos, grip, t["action"], None, cur_c)
            for name, p in preds.items():
                mse = ((p - target) ** 2).mean(dim=(2, 3))  # (B, M)
                row = np.array(
                    [
                        float(mse[:, 0].sum()),
                        float(mse[:, -1].sum()),
                        float(chamfer(p[:, 0], target[:, 0]).sum()),
                        float(chamfer(p[:, -1], target[:, -1]).sum()),
                    ]
                )
                sums[name] = sums.get(name, 0) + row
    keys = ("mse1", f"mse{windows.M}", "chamfer1", f"chamfer{windows.M}")
    return {name: dict(zip(keys, (s / n).tolist())) for name, s in sums.items()}
