"""The protocol every agent of the project follows, shared by :mod:`halffold.agents` and
:mod:`halffold.baselines` (both import it; neither imports the other).

- :class:`Agent`: ``reset(obs, info)`` after each env reset and ``act(obs, info)`` for each step,
  returning an action in the env's units (``Box(-1, 1, (3,))``: the gripper moves by
  ``action * v`` metres).
- :func:`rollout` and its :class:`Rollout`: one episode of an agent on an env, with its trajectory.
- :class:`RustAgent` and :func:`core_env`: an agent backed by a Rust policy that reads the env's
  true state.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from halffold import _core

__all__ = ["Agent", "Rollout", "rollout", "EnvTap", "core_env", "RustAgent"]


@runtime_checkable
class Agent(Protocol):
    """What every agent of the project implements."""

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        """Starts an episode (called right after ``env.reset``)."""

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        """The next action, float32 (3,), in the env's [-1, 1] units."""


class Rollout(NamedTuple):
    """One episode of an agent."""

    #: The final fold IoU (``info["final_iou"]``).
    final_iou: float
    #: Actions taken, (K, 3) in the env's units.
    actions: np.ndarray
    #: Gripper positions in metres, (K + 1, 3): at reset, then after each action.
    grippers: np.ndarray
    #: Fold IoU after each action, (K,) (the last one is the final IoU).
    ious: np.ndarray
    #: Rewards, (K,).
    rewards: np.ndarray
    #: Actions whose gripper ended outside the flat cloth's hull (the paper's c2).
    hull_exits: int


class EnvTap:
    """Wraps an env for :func:`rollout` and hands every info, the reset's then each step's, to
    :meth:`on_info` (frames, logs); the agent sees the env unchanged."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.unwrapped = env.unwrapped

    def on_info(self, info: dict[str, Any]) -> None:
        """Called after the reset and after each step."""

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.on_info(info)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.on_info(info)
        return obs, reward, terminated, truncated, info


def rollout(
    env: Any, agent: Agent, seed: int | None = None, options: Mapping[str, Any] | None = None, max_steps: int = 1000
) -> Rollout:
    """Resets ``env`` with ``seed`` (and ``options``), runs ``agent`` until the episode ends, and
    returns the final IoU and the trajectory."""
    obs, info = env.reset(seed=seed, options=dict(options) if options is not None else None)
    agent.reset(obs, info)
    actions: list[np.ndarray] = []
    grippers = [np.asarray(info["gripper"], np.float32)]
    ious: list[float] = []
    rewards: list[float] = []
    exits = 0
    terminated = truncated = False
    while not (terminated or truncated):
        if len(actions) >= max_steps:
            raise RuntimeError(f"the episode did not end within {max_steps} steps")
        a = np.asarray(agent.act(obs, info), dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        actions.append(a)
        grippers.append(np.asarray(info["gripper"], np.float32))
        ious.append(float(info.get("final_iou", info["iou"])))
        rewards.append(float(reward))
        exits += bool(info.get("hull_exit", False))
    return Rollout(
        final_iou=float(info.get("final_iou", info["iou"])),
        actions=np.asarray(actions, np.float32).reshape(-1, 3),
        grippers=np.asarray(grippers, np.float32).reshape(-1, 3),
        ious=np.asarray(ious, np.float32),
        rewards=np.asarray(rewards, np.float32),
        hull_exits=exits,
    )


def core_env(env: Any) -> Any:
    """The ``halffold._core.Env`` behind ``env`` (a ``HalfFoldEnv``, a Gymnasium wrapper of one,
    or a ``_core.Env`` itself)."""
    if isinstance(env, _core.Env):
        return env
    for candidate in (env, getattr(env, "unwrapped", None)):
        core = getattr(candidate, "core", None)
        if core is not None:
            return core() if callable(core) else core
    raise TypeError(f"not a HalfFold env: {type(env).__name__}")


class RustAgent:
    """An agent backed by a Rust policy (``halffold._core.Agent``) that reads ``env``'s true
    state; actions come back in the env's units."""

    def __init__(self, env: Any, core_agent: Any) -> None:
        self._env = core_env(env)
        self._agent = core_agent

    @property
    def name(self) -> str:
        """The policy's name."""
        return str(self._agent.name)

    def reset(self, obs: Any = None, info: dict[str, Any] | None = None) -> None:
        self._agent.reset(self._env)

    def act(self, obs: Any = None, info: dict[str, Any] | None = None) -> np.ndarray:
        return np.asarray(self._agent.act(self._env), np.float32)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name})"
