"""The cloth read from an episode's first frame: a linear read-out of (elastic, bending).

g_ψ never came to hold the cloth (``halffold probe``), yet the first observation shows it: the
grasped corner is lifted 1 cm at the reset, and how the cloth around it sags is a smooth function
of its stiffness. A ridge regression on the tracked upper half relative to the gripper reads the
normalised (elastic, bending) of held-out cloths at R² 1.00 from exact particles
(``bench/cloth_excitation.py``), which a set abstraction and a max pool cannot (they see the
frame's shape, not which point sits where). :class:`ClothReader` is that read-out, fitted in closed
form on the training data's first frames and then frozen; with ``cloth_reader`` in the model's
config its two numbers join z, so that f_θ is conditioned on the cloth it folds.

It needs the points in the order it was fitted on (the particles of one cloth geometry), not a
camera cloud resampled every frame.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from halffold.learn.probe import r2_score
from halffold.learn.train import CLOTH_CENTRE, CLOTH_SCALE

__all__ = ["ClothReader", "ridge_solve", "normalised_cloth"]

#: The penalties tried when fitting (chosen on a held-out part of the fitting cloths).
RIDGES = (1e-5, 1e-4, 1e-3, 1e-2)


def normalised_cloth(cloth: np.ndarray) -> np.ndarray:
    """(elastic, bending) N/m (..., 2) -> the normalised values the reader predicts (as the
    cloth loss's: [-1, 1] over the randomisation range)."""
    return (np.asarray(cloth, np.float64) - CLOTH_CENTRE) / CLOTH_SCALE


def ridge_solve(x: np.ndarray, y: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ridge regression (penalty ``ridge`` per sample) on standardised ``x`` (W, F) with an
    intercept, to ``y`` (W, T): ``(mean (F,), scale (F,), weights (F + 1, T))``, the last row of
    the weights the intercept. With more features than rows it solves the rows' system (the same
    solution)."""
    x1 = np.concatenate([x, np.ones((len(x), 1))], axis=1)
    mu, sd = x1.mean(0), x1.std(0) + 1e-9
    mu[-1], sd[-1] = 0.0, 1.0
    a = (x1 - mu) / sd
    if a.shape[1] <= a.shape[0]:
        w = np.linalg.solve(a.T @ a + ridge * len(a) * np.eye(a.shape[1]), a.T @ y)
    else:
        w = a.T @ np.linalg.solve(a @ a.T + ridge * len(a) * np.eye(len(a)), y)
    return mu[:-1], sd[:-1], w


def _features(points: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    return (np.asarray(points, np.float64) - np.asarray(gripper, np.float64)[:, None]).reshape(len(points), -1)


class ClothReader(nn.Module):
    """Normalised (elastic, bending) (B, 2) from a first frame's ``points`` (B, P, 3) and
    ``gripper`` (B, 3): a frozen linear map (buffers, saved with the model's weights)."""

    mean: Tensor
    scale: Tensor
    weight: Tensor
    bias: Tensor

    def __init__(self, num_points: int) -> None:
        super().__init__()
        f = 3 * int(num_points)
        self.num_points = int(num_points)
        self.register_buffer("mean", torch.zeros(f))
        self.register_buffer("scale", torch.ones(f))
        self.register_buffer("weight", torch.zeros(f, 2))
        self.register_buffer("bias", torch.zeros(2))

    def fit(self, points: np.ndarray, gripper: np.ndarray, cloth: np.ndarray, seed: int = 0) -> dict[str, float]:
        """Fits the read-out on first frames (N, P, 3), their grippers (N, 3) and cloths (N, 2)
        (N/m), the penalty chosen on a quarter of the distinct cloths held out; returns that
        choice's held-out R² (elastic, bending) and the penalty."""
        x, y = _features(points, gripper), normalised_cloth(cloth)
        if x.shape[1] != self.mean.numel():
            raise ValueError(f"the reader reads {self.num_points} points, the frames have {points.shape[1]}")
        cloths, which = np.unique(np.round(y, 9), axis=0, return_inverse=True)
        if len(cloths) < 8:
            raise ValueError(
                f"the cloth reader is fitted on frames of many cloths, got {len(cloths)}: "
                "add data of `halffold collect --randomize`"
            )
        held = np.isin(which.ravel(), np.random.default_rng(seed).permutation(len(cloths))[: len(cloths) // 4])
        best: tuple[float, float, np.ndarray] | None = None
        for ridge in RIDGES:
            mu, sd, w = ridge_solve(x[~held], y[~held], ridge)
            r2 = r2_score(((x[held] - mu) / sd) @ w[:-1] + w[-1], y[held])
            if best is None or float(r2.mean()) > best[0]:
                best = (float(r2.mean()), ridge, r2)
        assert best is not None
        mu, sd, w = ridge_solve(x, y, best[1])
        with torch.no_grad():
            self.mean.copy_(torch.as_tensor(mu))
            self.scale.copy_(torch.as_tensor(sd))
            self.weight.copy_(torch.as_tensor(w[:-1]))
            self.bias.copy_(torch.as_tensor(w[-1]))
        return {"r2_elastic": float(best[2][0]), "r2_bending": float(best[2][1]), "ridge": best[1]}

    def score(self, points: np.ndarray, gripper: np.ndarray, cloth: np.ndarray) -> list[float | None]:
        """R² (elastic, bending) of the read-out on first frames with known cloths (None for a
        stiffness that does not vary among them)."""
        with torch.no_grad():
            pred = self(
                torch.as_tensor(points, dtype=torch.float32, device=self.mean.device),
                torch.as_tensor(gripper, dtype=torch.float32, device=self.mean.device),
            )
        truth = normalised_cloth(cloth)
        r2 = r2_score(pred.cpu().numpy().astype(np.float64), truth)
        return [float(v) if truth[:, i].std() > 0 else None for i, v in enumerate(r2)]

    def forward(self, points: Tensor, gripper: Tensor) -> Tensor:
        if points.shape[-2] != self.num_points:
            raise ValueError(
                f"the cloth reader reads a first frame of {self.num_points} tracked points, got {points.shape[-2]} "
                "(another cloth geometry, or a camera cloud)"
            )
        x = (points - gripper.unsqueeze(-2)).reshape(points.shape[0], -1)
        return ((x - self.mean) / self.scale) @ self.weight + self.bias
