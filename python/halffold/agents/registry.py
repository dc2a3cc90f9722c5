"""The registry of agents by name, for ``halffold bench`` and ``halffold.evaluate``: a name -> a factory ``factory(env, seed, **config)``
that returns an agent of the project's protocol (:class:`halffold.agents.Agent`: ``reset(obs,
info)`` and ``act(obs, info)``).

Adding an agent:

- from the command line, ``halffold bench --agent-entry mypkg.agents:make_agent`` (or
  ``NAME=mypkg.agents:make_agent``), where ``make_agent(env, seed, **config)`` returns the agent
  (imported with :func:`load`);
- from an installed package, an entry point in the group ``halffold.agents``
  (``[project.entry-points."halffold.agents"] my-agent = "mypkg.agents:make_agent"``);
- from Python, :func:`register`.

The factory is called once per fold, on a fresh env, with the fold's agent seed.

An entry that reproduces a row of the paper names it (``paper``), and may say how the paper ran
it (``papers_settings``, e.g. AdaFold's ``{"model": "small"}``) and which settings only change its
compute (``budget``, e.g. ``candidates``): any other setting makes a variant, a leaderboard row of
its own named by its settings (``Entry.is_variant``).

:func:`resolve` never imports a module named in its argument: it knows the registered names and
the installed entry points only. Reading a results directory resolves its records' ``entry`` with
it, so a record cannot make HalfFold import code. ``module:function`` is imported only by
:func:`load`, which ``halffold bench`` calls for ``--agent-entry`` and Python code may call itself.

The scripted agents and the oracle are registered here. The learned ones (AdaFold, its ablations,
DDPG-Critic, the SB3 policies) live in packages above this one (``halffold.learn``, ``halffold.rl``)
and come in the way any user's agent does, through the ``halffold.agents`` entry points of the
installed package (``pyproject.toml``): an entry point names a factory or an :class:`Entry`.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

__all__ = ["Entry", "AgentUnavailable", "UnknownAgent", "AGENTS", "register", "get", "resolve", "load", "names", "lazy"]

Factory = Callable[..., Any]


class AgentUnavailable(RuntimeError):
    """An agent cannot run on this installation (e.g. its checkpoint is missing)."""


class UnknownAgent(KeyError):
    """A name that is neither registered nor an installed entry point."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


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
    #: The paper's agent as the paper ran it: each setting's value in its protocol (e.g. the model
    #: the protocol trained). Any other setting, or another value, makes a variant (a row of its
    #: own, named by its settings), except those of :attr:`budget`. None (the default): the
    #: entry's settings never make a variant.
    papers_settings: dict[str, Any] | None = None
    #: Settings that change what the agent is given, not what it is (compute: candidates, threads).
    budget: frozenset[str] = frozenset()

    def unavailable(self, config: dict[str, Any]) -> str | None:
        return self.check(config)

    def is_variant(self, config: dict[str, Any]) -> bool:
        """Whether ``config`` sets the agent up otherwise than the paper did (:attr:`papers_settings`)."""
        papers = self.papers_settings
        if papers is None:
            return False
        return any(k not in self.budget and papers.get(k, object()) != v for k, v in config.items())


AGENTS: dict[str, Entry] = {}


def register(
    name: str,
    factory: Factory,
    *,
    description: str = "",
    paper: str | None = None,
    check: Callable[[dict[str, Any]], str | None] | None = None,
    papers_settings: dict[str, Any] | None = None,
    budget: frozenset[str] | set[str] = frozenset(),
) -> Entry:
    """Registers ``factory(env, seed, **config)`` under ``name`` (replacing any entry of that name);
    the keywords are :class:`Entry`'s fields."""
    entry = Entry(name, factory, description, paper, check or (lambda config: None), papers_settings, frozenset(budget))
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


def _entry_point(name: str) -> Entry | None:
    """The installed ``halffold.agents`` entry point ``name``, registered, or None."""
    for ep in metadata.entry_points(group="halffold.agents"):
        if ep.name == name:
            obj = ep.load()
            if isinstance(obj, Entry):
                AGENTS[name] = dataclasses.replace(obj, name=name)
                return AGENTS[name]
            return register(name, obj, description=f"entry point {ep.value}")
    return None


def names() -> list[str]:
    """Every agent name this installation knows: registered, or an installed entry point."""
    return sorted(set(AGENTS) | {ep.name for ep in metadata.entry_points(group="halffold.agents")})


def resolve(spec: str) -> Entry:
    """The entry for ``spec``: a registered name or an installed ``halffold.agents`` entry point.
    Never imports a ``module:function`` it is given (:func:`load` does)."""
    if spec in AGENTS:
        return AGENTS[spec]
    entry = _entry_point(spec)
    if entry is not None:
        return entry
    hint = " (a module:function is imported only when given with --agent-entry)" if ":" in spec else ""
    known = ", ".join(n for n in names() if ":" not in n)
    raise UnknownAgent(f"unknown agent {spec!r}{hint}; known: {known}")


def load(spec: str) -> Entry:
    """:func:`resolve`, and for ``module:function`` the function imported and registered under
    that string: for a target the user names (``--agent-entry``, Python), never for one read from
    a file."""
    if spec in AGENTS or ":" not in spec:
        return resolve(spec)
    return register(spec, _load_object(spec), description=f"entry {spec}")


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
    from halffold.baselines import TUNED_SHAPE, FixedShape

    shape = dict(TUNED_SHAPE)
    shape.update(config.pop("shape", {}))
    return FixedShape(env, shape=shape, **config)


def _oracle(env: Any, seed: int, **config: Any) -> Any:
    from halffold.agents import OracleAgent

    return OracleAgent(env, seed=seed, **config)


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


def lazy(target: str) -> Callable[..., Any]:
    """``module:function``, imported at its first call (so listing the agents imports no torch)."""

    def call(*args: Any, **kwargs: Any) -> Any:
        return _load_object(target)(*args, **kwargs)

    return call
