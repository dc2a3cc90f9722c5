"""Agents of the HalfFold benchmark: one protocol, one rollout helper, and the MPPI planner.

Every agent of the project follows :class:`Agent`: ``reset(obs, info)`` after each env reset and
``act(obs, info)`` for each step, returning an action in the env's units (``Box(-1, 1, (3,))``:
the gripper moves by ``action * v`` metres). An agent that needs the true simulator state, like
the oracle, is given the env when it is made.

- :class:`OracleAgent`: AdaFold-Oracle, MPPI on the simulator itself (the leaderboard's upper
  bound); the planner and every rollout run in Rust, in parallel.
- :class:`MppiAgent`: the same planner with any Python model of the cloth (e.g. a torch
  network): ask → predict → cost → tell, without copying the planner.
- :func:`rollout`: one episode of an agent on an env, with its trajectory.

Example::

    import gymnasium as gym
    import halffold
    from halffold.agents import OracleAgent, rollout

    env = gym.make("HalfFold-v0")
    agent = OracleAgent(env, candidates=32, seed=0)
    result = rollout(env, agent, seed=0)
    print(result.final_iou)
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from halffold import _core
from halffold.protocol import Agent, Rollout, RustAgent, core_env, rollout

__all__ = [
    "Agent",
    "Rollout",
    "rollout",
    "core_env",
    "RustAgent",
    "OracleAgent",
    "PlannerAgent",
    "MppiAgent",
    "Model",
    "mppi_config",
    "MPPI_DEFAULTS",
    "MPPI_SETTINGS",
    "batch_cost",
    "ensemble_cost",
    "t0_reference",
    "mppi_weights",
]

#: The planner's defaults (the paper's: N = 100, H = 12, T = 12, lambda = 0.01, covariance 0.01
#: in units of (a/v)^2, w1 = 1, w2 = 0.03, beta = 0.5).
MPPI_DEFAULTS: dict[str, Any] = json.loads(_core.MPPI_DEFAULT_CONFIG)
#: The names :func:`mppi_config` takes (the cost's weights at the top level), sorted.
MPPI_SETTINGS: tuple[str, ...] = tuple(sorted({*MPPI_DEFAULTS, *MPPI_DEFAULTS["cost"]} - {"cost"}))


def mppi_config(**overrides: Any) -> dict[str, Any]:
    """The planner's config: :data:`MPPI_DEFAULTS` with ``overrides`` (``candidates``,
    ``horizon``, ``planned_steps``, ``temperature``, ``covariance``, ``init`` ("zero", "random",
    "triangular"), ``open_loop``, ``reach_tolerance``, ``max_tries``; cost weights ``w1``,
    ``w2``, ``beta``, ``hull_margin`` at the top level or in ``cost``)."""
    config = json.loads(json.dumps(MPPI_DEFAULTS))
    cost = dict(config["cost"])
    for key in ("w1", "w2", "beta", "hull_margin", "cell"):
        if key in overrides:
            cost[key] = overrides.pop(key)
    cost.update(overrides.pop("cost", {}) or {})
    unknown = set(overrides) - set(config)
    if unknown:
        raise TypeError(f"unknown MPPI settings: {sorted(unknown)}")
    config.update(overrides)
    config["cost"] = cost
    return config


class OracleAgent(RustAgent):
    """AdaFold-Oracle: MPPI whose model is the simulator itself. Each step rolls every candidate
    out from the env's true state on clones, in parallel (Rust, GIL released), and executes the
    first action of the updated plan; ``open_loop=True`` plans once at t = 0 (AdaFold-OL).

    Settings as in :func:`mppi_config` (e.g. ``candidates=32``); ``seed`` seeds the planner
    (episode k of an agent uses its own stream)."""

    def __init__(self, env: Any, *, seed: int = 0, **settings: Any) -> None:
        self.config = mppi_config(**settings)
        super().__init__(env, _core.Agent.oracle(core_env(env), json.dumps(self.config), seed))


#: A Python model for :class:`MppiAgent`: ``model(obs, info, actions, paths)`` with ``actions``
#: and ``paths`` (N, L, 3) in metres (the candidates and their gripper positions) returns the
#: predicted upper half after each action, (N, L, P, 3) float32; an ensemble returns one
#: prediction per member, (E, N, L, P, 3), and the planner weighs the mean of their costs.
Model = Callable[[Any, dict[str, Any], np.ndarray, np.ndarray], np.ndarray]


class PlannerAgent:
    """What every agent planning with the Rust MPPI planner (``ask`` / ``tell``) shares: the env's
    core, its action norm, the planner's config and seed, and the reset that seeds episode k of
    the agent with its own stream. Subclasses score the candidates (:class:`MppiAgent` with a
    model of the cloth, DDPG-Critic with a value function)."""

    def __init__(self, env: Any, *, seed: int = 0, **settings: Any) -> None:
        self._env = core_env(env)
        self._v = float(self._env.action_norm)
        self.config = mppi_config(**settings)
        self._seed = int(seed)
        self._episodes = 0
        self.planner = _core.Mppi.from_env(self._env, config_json=json.dumps(self.config), seed=self._seed)

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        self.planner.reset(self._seed + 7919 * self._episodes, env=self._env)
        self._episodes += 1

    def _units(self, action: Any) -> np.ndarray:
        """A planner's action (metres) in the env's [-1, 1] action units."""
        return (np.asarray(action, np.float32) / self._v).astype(np.float32)


class MppiAgent(PlannerAgent):
    """MPPI with a Python model of the cloth: at each step ``ask`` (Rust samples N candidates),
    ``model`` predicts the upper half after every action, the paper's cost scores them (Rust,
    parallel IoUs), and ``tell`` returns the action. The bottom half and the hull are those of the
    t = 0 observation (:func:`t0_reference`): in the camera modes the labelled camera cloud, never
    the simulator's particles, as on a real robot.

    ``env`` is read at each reset for the fold's geometry (start, place, workspace); the model sees
    only what the agent is given (obs, info). ``on_plan``, when set, is called at each planned
    step with ``(obs, info, actions, lengths)``, the candidates before they are scored (e.g.
    ``collect --branches`` runs some of them in the simulator)."""

    def __init__(self, env: Any, model: Model, *, seed: int = 0, **settings: Any) -> None:
        super().__init__(env, seed=seed, **settings)
        self.model = model
        self.on_plan: Callable[[Any, dict[str, Any], np.ndarray, np.ndarray], None] | None = None
        #: The t = 0 bottom half (B, 3) and hull (V, 2) the cost scores against.
        self.bottom = np.zeros((0, 3), np.float32)
        self.hull = np.zeros((0, 2), np.float32)

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        super().reset(obs, info)
        self.bottom, self.hull = t0_reference(obs, info, self._env)

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        gripper = np.asarray(info["gripper"], np.float32)
        p = self.planner
        if p.horizon == 0:
            a = p.straight_step(gripper)
        elif self.config["open_loop"] and p.step_index > 0:
            a = p.advance()
            if a is None:
                a = p.straight_step(gripper)
        else:
            actions, paths, lengths, _h = p.ask(gripper)
            if self.on_plan is not None:
                self.on_plan(obs, info, actions, lengths)
            upper = np.ascontiguousarray(self.model(obs, info, actions, paths), dtype=np.float32)
            a = p.tell(self.cost(upper))
        return self._units(a)

    def cost(self, upper: np.ndarray) -> np.ndarray:
        """The paper's cost of each candidate (N,) from the predicted upper half (N, L, P, 3), or
        the mean of an ensemble's costs from (E, N, L, P, 3): averaging costs, not clouds, keeps
        each member's fold sharp where their mean cloud would blur it."""
        if upper.ndim == 5:
            return ensemble_cost([self.planner.cost(member, self.bottom, self.hull) for member in upper])
        return self.planner.cost(upper, self.bottom, self.hull)


def ensemble_cost(costs: Sequence[np.ndarray]) -> np.ndarray:
    """An ensemble's cost of each candidate (N,) float32: the mean of its members' (summed in float64)."""
    return np.stack(costs).mean(axis=0, dtype=np.float64).astype(np.float32)


def t0_reference(obs: Any, info: dict[str, Any], env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The bottom half (B, 3) and the cloth's hull (V, 2) a planner scores against, from the t = 0
    observation. Particle modes observe the particles themselves: their bottom half (labels 0) and
    the hull the task publishes for its flat cloth. Camera modes read the camera cloud only: the
    valid points labelled bottom (without labels, those on the place side of the fold line, the
    perpendicular bisector of pick and place) and the hull of every valid point."""
    points = np.asarray(obs["points"], np.float32)
    labels = np.asarray(obs["labels"])
    if "valid" not in obs:
        return np.ascontiguousarray(points[labels == 0]), np.asarray(env.hull, np.float32).reshape(-1, 2)
    keep = np.asarray(obs["valid"]).astype(bool)
    cloud, labels = points[keep], labels[keep]
    if np.any(labels >= 0):
        bottom = cloud[labels == 0]
    else:
        pick = np.asarray(info["gripper"], np.float64)[:2]
        place = np.asarray(obs["place"], np.float64)[:2]
        bottom = cloud[((cloud[:, :2] - (pick + place) / 2) @ (place - pick)) > 0]
    return np.ascontiguousarray(bottom, np.float32), np.asarray(_core.convex_hull(cloud), np.float32)


def batch_cost(
    upper: np.ndarray,
    paths: np.ndarray,
    lengths: np.ndarray,
    horizon: int,
    bottom: np.ndarray,
    hull: np.ndarray,
    **cost: float,
) -> np.ndarray:
    """The paper's cost J of N candidates (Rust, parallel IoUs): ``upper`` (N, L, P, 3) predicted
    upper halves, ``paths`` (N, L, 3) gripper positions, ``lengths`` (N,), ``horizon`` H_t,
    ``bottom`` (B, 3), ``hull`` (V, 2); weights ``w1``, ``w2``, ``beta``, ``hull_margin``."""
    cfg = dict(MPPI_DEFAULTS["cost"])
    cfg.update(cost)
    return np.asarray(
        _core.mppi_batch_cost(
            np.ascontiguousarray(upper, np.float32),
            np.ascontiguousarray(paths, np.float32),
            np.ascontiguousarray(lengths, np.int64),
            int(horizon),
            np.ascontiguousarray(bottom, np.float32),
            np.ascontiguousarray(hull, np.float32),
            json.dumps(cfg),
        )
    )


def mppi_weights(costs: np.ndarray, temperature: float) -> np.ndarray:
    """The weights of Eq. (3): softmax of ``-(J - min J) / temperature``."""
    return np.asarray(_core.mppi_weights(np.ascontiguousarray(costs, np.float32), float(temperature)))
