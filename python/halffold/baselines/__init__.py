"""Scripted baselines of the AdaFold paper (SPEC section 4), as agents of the project's protocol
(:class:`halffold.protocol.Agent`). The paths and the sampling run in Rust (``halffold-baselines``),
so Python and Rust give the same folds.

- :class:`Triangular`: lifted corner -> apex at the xy midpoint of pick and place (0.08 m) ->
  place, legs split into steps of at most v.
- :class:`Random`: T = 12 random moves (cosine >= 0 to place - pick, norm v), then straight to
  the place; seeded.
- :class:`FixedShape`: any shape of the reference code's family (``straight``, ``linear``,
  ``triangular``, ``trapezoid``, ``arc3d``), e.g. ``FixedShape(env, kind="arc3d", height=0.05,
  alpha=0.9, offset=0.03)``; :func:`reference_grid` lists the grid-search shapes.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from halffold import _core
from halffold.protocol import RustAgent, core_env

__all__ = ["Triangular", "Random", "FixedShape", "reference_grid", "fixed_path", "TRIANGULAR_HEIGHT", "TUNED_SHAPE"]

#: The paper's apex height of the Triangular path, in metres (``halffold-baselines``'s).
TRIANGULAR_HEIGHT: float = _core.TRIANGULAR_HEIGHT
#: The best fixed shape of the reference grid, tuned on the training cloth (docs/BENCHMARKS.md).
TUNED_SHAPE = {"kind": "arc3d", "height": 0.08, "alpha": 0.7, "offset": 0.07}


def reference_grid() -> list[dict[str, Any]]:
    """The reference code's grid of fixed shapes plus Straight and Triangular (71), as dicts
    (``{"kind": "arc3d", "height": 0.05, "alpha": 0.9, "offset": 0.03}``)."""
    grid: list[dict[str, Any]] = json.loads(_core.reference_grid_json())
    return grid


def fixed_path(env: Any, shape: dict[str, Any], reference_split: bool = False) -> np.ndarray:
    """Gripper positions (K, 3) in metres along ``shape`` for ``env``'s current episode."""
    return np.asarray(_core.fixed_path(core_env(env), json.dumps(shape), reference_split))


class Triangular(RustAgent):
    """The paper's Triangular baseline."""

    def __init__(self, env: Any) -> None:
        super().__init__(env, _core.Agent.triangular(core_env(env)))


class Random(RustAgent):
    """The paper's Random baseline (seeded: episode k of an agent draws from its own stream)."""

    def __init__(self, env: Any, seed: int = 0, steps: int = 12) -> None:
        super().__init__(env, _core.Agent.random(core_env(env), seed, steps))


class FixedShape(RustAgent):
    """A fixed path of the reference family: ``FixedShape(env, kind, **params)`` or
    ``FixedShape(env, shape=dict)``; ``reference_split`` cuts legs into ``int(len / v)`` steps."""

    def __init__(
        self,
        env: Any,
        kind: str | None = None,
        *,
        shape: dict[str, Any] | None = None,
        reference_split: bool = False,
        **params: float,
    ) -> None:
        if shape is None:
            if kind is None:
                raise TypeError("give a shape kind or shape=dict")
            shape = {"kind": kind, **params}
        self.shape = dict(shape)
        super().__init__(env, _core.Agent.fixed(core_env(env), json.dumps(self.shape), reference_split))
