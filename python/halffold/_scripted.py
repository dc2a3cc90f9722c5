"""Two scripted policies for ``halffold demo`` only: Triangular and Random (SPEC section 4).

Temporary: these are replaced by ``halffold.baselines`` (the Rust baselines) once they land. Do
not build on them; they act through the public Gymnasium API only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["Triangular", "RandomFold", "APEX_HEIGHT"]

#: Apex height of the Triangular path in metres.
APEX_HEIGHT = 0.08


def _split(start: np.ndarray, end: np.ndarray, v: float) -> list[np.ndarray]:
    """Displacements from ``start`` to ``end`` in equal steps no longer than ``v``."""
    leg = end - start
    n = max(1, math.ceil(float(np.linalg.norm(leg)) / v - 1e-9))
    return [leg / n for _ in range(n)]


def _toward(gripper: np.ndarray, place: np.ndarray, v: float) -> np.ndarray:
    d = place - gripper
    norm = float(np.linalg.norm(d))
    return d if norm <= v else d * (v / norm)


class Triangular:
    """Lifted corner -> apex at the xy midpoint of pick and place, z = 0.08 m -> place."""

    name = "Triangular"

    def __init__(self, action_norm: float) -> None:
        self.v = action_norm
        self._plan: list[np.ndarray] = []

    def reset(self, obs: Mapping[str, Any]) -> None:
        pick = np.asarray(obs["gripper"], dtype=np.float64)
        place = np.asarray(obs["place"], dtype=np.float64)
        apex = np.array([(pick[0] + place[0]) / 2, (pick[1] + place[1]) / 2, APEX_HEIGHT])
        self._plan = _split(pick, apex, self.v) + _split(apex, place, self.v)

    def act(self, obs: Mapping[str, Any]) -> np.ndarray:
        if self._plan:
            d = self._plan.pop(0)
        else:
            d = _toward(np.asarray(obs["gripper"], np.float64), np.asarray(obs["place"], np.float64), self.v)
        return (d / self.v).astype(np.float32)


class RandomFold:
    """12 random moves of norm v with cosine >= 0 to place - pick, then straight to the place."""

    name = "Random"

    def __init__(self, action_norm: float, seed: int | None = None, planned_steps: int = 12) -> None:
        self.v = action_norm
        self.rng = np.random.default_rng(seed)
        self.planned_steps = planned_steps
        self._t = 0
        self._direction = np.zeros(3)

    def reset(self, obs: Mapping[str, Any]) -> None:
        self._t = 0
        self._direction = np.asarray(obs["place"], np.float64) - np.asarray(obs["gripper"], np.float64)

    def act(self, obs: Mapping[str, Any]) -> np.ndarray:
        self._t += 1
        if self._t <= self.planned_steps:
            d = self.rng.normal(size=3)
            d /= np.linalg.norm(d)
            if float(d @ self._direction) < 0:
                d = -d
            return d.astype(np.float32)
        d = _toward(np.asarray(obs["gripper"], np.float64), np.asarray(obs["place"], np.float64), self.v)
        return (d / self.v).astype(np.float32)
