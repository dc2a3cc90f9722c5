"""Crossings of the Python/Rust boundary per ``reset`` and per ``step`` of ``HalfFold-v0``: every
attribute read or method call on the native env (``halffold._core.Env``) or batch, counted through a
proxy. Each ``reset``/``step`` should be one crossing.

    python bench/bench_crossings.py
"""

from __future__ import annotations

from typing import Any

import halffold
import numpy as np


class Counting:
    """Forwards to ``target``, counting each attribute read (a getter or a method lookup)."""

    def __init__(self, target: Any) -> None:
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "count", 0)

    def __getattr__(self, name: str) -> Any:
        object.__setattr__(self, "count", self.count + 1)
        return getattr(self._target, name)


def count(env: Any, method: str, *args: Any, **kwargs: Any) -> int:
    """Crossings of one ``env.<method>(*args, **kwargs)`` call."""
    proxy = Counting(env._core)
    env._core = proxy
    try:
        getattr(env, method)(*args, **kwargs)
    finally:
        env._core = proxy._target
    return int(proxy.count)


def main() -> None:
    for obs_mode in ("particles", "camera"):
        env = halffold.HalfFoldEnv(obs_mode=obs_mode)
        reset = count(env, "reset", seed=0)
        step = count(env, "step", np.zeros(3, np.float32))
        print(f"single env, {obs_mode}: {reset} crossing(s) per reset, {step} per step")
    vec = halffold.HalfFoldVectorEnv(num_envs=4)
    reset = count(vec, "reset", seed=0)
    step = count(vec, "step", np.zeros((4, 3), np.float32))
    print(f"vector env (4 envs), particles: {reset} crossing(s) per reset, {step} per step")


if __name__ == "__main__":
    main()
