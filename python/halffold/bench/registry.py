"""The agent registry of ``halffold bench``: a name -> a factory ``factory(env, seed, **config)``
that returns an agent of the project's protocol (:class:`halffold.agents.Agent`: ``reset(obs,
info)`` and ``act(obs, info)``).

Adding an agent:

- from the command line, ``halffold bench --agent-entry mypkg.agents:make_agent`` (or
  ``NAME=mypkg.agents:make_agent``), where ``make_agent(env, seed, **config)`` returns the agent;
- from an installed package, an entry point in the group ``halffold.agents``
  (``[project.entry-points."halffold.agents"] my-agent = "mypkg.agents:make_agent"``);
- from Python, :func:`register`.

The factory is called once per fold, on a fresh env, with the fold's agent seed.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["Entry", "AgentUnavailable", "AGENTS", "register", "get", "resolve", "TUNED_SHAPE"]

#: The best fixed shape of the reference grid, tuned on the training cloth (docs/BENCHMARKS.md).
TUNED_SHAPE = {"kind": "arc3d", "height": 0.08, "alpha": 0.7, "offset": 0.07}

Factory = Callable[..., Any]


class AgentUnavailable(RuntimeError):
    """An agent cannot run on this installation (e.g. its checkpoint is missing)."""


@dataclass(frozen=True)
class Entry:
    """A registered agent."""

    name: str
    factory: Factory
    description: str = ""
    #: The row of the paper's Table I it reproduces, if any.
    paper: str | None = None
    #: ``check(config)`` returns why the agent cannot run, or None.
    check: Callable[[dict[str, Any]], str | None] = field(default=lambda config: None)

    def unavailable(self, config: dict[str, Any]) -> str | None:
        return self.check(config)


AGENTS: dict[str, Entry] = {}


def register(
    name: str,
    factory: Factory,
    *,
    description: str = "",
    paper: str | None = None,
    check: Callable[[dict[str, Any]], str | None] | None = None,
) -> Entry:
    """Registers ``factory(env, seed, **config)`` under ``name`` (replacing any entry of that name)."""
    entry = Entry(name, factory, description, paper, check or (lambda config: None))
    AGENTS[name] = entry
    return entry


def _load_object(spec: str) -> Any:
    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise ValueError(f"an agent entry is 'module:function', got {spec!r}")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def resolve(spec: str) -> Entry:
    """The entry for ``spec``: a registered name, an installed ``halffold.agents`` entry point, or
    ``module:function``."""
    if spec in AGENTS:
        return AGENTS[spec]
    for ep in metadata.entry_points(group="halffold.agents"):
        if ep.name == spec:
            return register(spec, ep.load(), description=f"entry point {ep.value}")
    if ":" in spec:
        return register(spec, _load_object(spec), description=f"entry {spec}")
    raise KeyError(f"unknown agent {spec!r}; registered: {', '.join(sorted(AGENTS))}, or give module:function")


def get(name: str) -> Entry:
    """Alias of :func:`resolve`."""
    return resolve(name)


# -- the built-in agents ---------------------------------------------------------------------------


def _random(env: Any, seed: int, **config: Any) -> Any:
    from halffold.baselines import Random

    return Random(env, seed=seed, **config)


def _triangular(env: Any, seed: int, **config: Any) -> Any:
    from halffold.baselines import Triangular

    return Triangular(env, **config)


def _fixed_shape(env: Any, seed: int, **config: Any) -> Any:
    from halffold.baselines import FixedShape

    shape = dict(TUNED_SHAPE)
    shape.update(config.pop("shape", {}))
    return FixedShape(env, shape=shape, **config)


def _oracle(env: Any, seed: int, **config: Any) -> Any:
    from halffold.agents import OracleAgent

    return OracleAgent(env, seed=seed, **config)


_LEARNED = {
    "adafold": ("AdaFold", "small"),
    "adafold-ol": ("AdaFoldOL", "small"),
    "adafold-nl": ("AdaFoldNL", "small-nl"),
}


def _checkpoint(name: str, config: dict[str, Any]) -> Path | None:
    if config.get("model") is not None:
        return Path(config["model"])
    from halffold.learn.agents import SHIPPED

    return Path(SHIPPED[_LEARNED[name][1]])


def _learned_check(name: str) -> Callable[[dict[str, Any]], str | None]:
    def check(config: dict[str, Any]) -> str | None:
        try:
            path = _checkpoint(name, config)
        except ImportError as err:  # torch or the learn extra is missing
            return f"{name} needs the learn extra ({err})"
        if path is not None and not path.exists():
            return (
                f"{name} needs a trained checkpoint and {path} is missing: train one with "
                f"`halffold train` and pass it with --agents '{name},model=PATH'"
            )
        return None

    return check


def _learned(name: str) -> Factory:
    def factory(env: Any, seed: int, **config: Any) -> Any:
        reason = _learned_check(name)(config)
        if reason:
            raise AgentUnavailable(reason)
        from halffold.learn import agents

        # One torch thread unless told otherwise: the folds are the parallelism, and two intra-op
        # threads made a fold ~4x costlier in CPU on the shared 2-core machine (same results).
        config.setdefault("threads", 1)
        return getattr(agents, _LEARNED[name][0])(env, seed=seed, **config)

    return factory


register(
    "random",
    _random,
    paper="Random",
    description="the paper's Random: 12 random moves (cosine >= 0 to the place), then straight to it",
)
register("triangular", _triangular, paper="Triangular", description="the paper's Triangular path, apex 0.08 m")
register(
    "tuned-shape",
    _fixed_shape,
    description="the best fixed shape of the reference grid on the training cloth, arc3d(0.08, 0.7, 0.07), "
    "run unchanged on every cloth",
)
register("oracle", _oracle, description="AdaFold-Oracle: MPPI on the true simulator (settings: candidates, ...)")
for _name, _row in (("adafold", "AdaFold"), ("adafold-ol", "AdaFold-OL"), ("adafold-nl", "AdaFold-NL")):
    register(
        _name,
        _learned(_name),
        paper=_row,
        check=_learned_check(_name),
        description=f"{_row}: MPPI on the learned model (settings: model=PATH, candidates, threads, ...)",
    )


def _lazy(target: str) -> Callable[..., Any]:
    """``module:function``, imported at its first call (so listing the agents imports no torch)."""

    def call(*args: Any, **kwargs: Any) -> Any:
        return _load_object(target)(*args, **kwargs)

    return call


register(
    "rl",
    _lazy("halffold.rl.agent:make_agent"),
    check=_lazy("halffold.rl.agent:check"),
    description="a policy of `halffold rl train` (SAC, TD3, PPO, DDPG; particle tracks; settings: checkpoint=DIR)",
)


register(
    "ddpg-critic",
    _lazy("halffold.rl.critic_agent:make_agent"),
    paper="DDPG-Critic",
    check=_lazy("halffold.rl.critic_agent:check"),
    description="DDPG-Critic: a per-point critic trained offline (`halffold rl offline`) picks the best of the "
    "sampler's candidates (settings: checkpoint=DIR, default the shipped critic; select=sequence|best|mppi; "
    "candidates, ...)",
)
