"""HalfFold's exceptions, rooted at :class:`HalfFoldError` (defined with the native module,
which raises them; see ``halffold._core``). Errors about a value you passed are also
:class:`ValueError`; an ended episode, a misused planner or a simulator bug are also
:class:`RuntimeError`. ``ConfigError.field`` names the argument or dotted config field."""

from __future__ import annotations

from halffold._core import (
    ActionError,
    ConfigError,
    EpisodeOverError,
    HalfFoldError,
    InternalError,
    PlannerError,
    SnapshotError,
)

__all__ = [
    "HalfFoldError",
    "ConfigError",
    "ActionError",
    "EpisodeOverError",
    "SnapshotError",
    "PlannerError",
    "InternalError",
]
