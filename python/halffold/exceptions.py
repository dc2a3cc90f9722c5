"""HalfFold's exceptions, rooted at :class:`HalfFoldError` (defined with the native module,
which raises them; see ``halffold._core``). Errors about a value you passed are also
:class:`ValueError`; an ended episode, a misused planner or a simulator bug are also
:class:`RuntimeError`. ``ConfigError.field`` names the argument or dotted config field."""

from __future__ import annotations

import json
from typing import Any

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


class UsageError(ValueError):
    """A command-line value that cannot be used (named with what is wrong): the command prints it
    in one line and exits with status 2."""


def json_object(flag: str, text: str, what: str, example: str) -> dict[str, Any]:
    """The JSON object that ``flag`` holds (``what``: "env kwargs", ...); anything else is a
    :class:`UsageError` naming the flag, with ``example``."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise UsageError(
            f"{flag} {text!r}: not JSON ({err}); {flag} must be a JSON object of {what}, e.g. '{example}'"
        ) from None
    if not isinstance(value, dict):
        raise UsageError(f"{flag} {text!r}: a JSON object of {what}, got {type(value).__name__}, e.g. '{example}'")
    return value
