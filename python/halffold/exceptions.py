"""HalfFold's exceptions, rooted at :class:`HalfFoldError`.

Every error of the simulator crosses the Rust boundary once and becomes one of these (the mapping
lives in ``python/src/errors.rs``). Errors about a value you passed are also :class:`ValueError`,
so ``except ValueError`` keeps working; an ended episode is also a :class:`RuntimeError`.

=========================  ==========================  =========================================
exception                  also a                      raised when
=========================  ==========================  =========================================
:class:`ConfigError`       ``ValueError``              a config value, kwarg or reset option is
                                                       out of range or unknown (``field`` names it)
:class:`ActionError`       ``ValueError``              an action is NaN/inf or of the wrong shape
:class:`EpisodeOverError`  ``RuntimeError``            ``step`` after the episode has ended
:class:`SnapshotError`     ``ValueError``              a state does not belong to this env
:class:`InternalError`     ``RuntimeError``            the simulator panicked (a bug: please report)
=========================  ==========================  =========================================
"""

from __future__ import annotations

__all__ = [
    "HalfFoldError",
    "ConfigError",
    "ActionError",
    "EpisodeOverError",
    "SnapshotError",
    "InternalError",
]


class HalfFoldError(Exception):
    """Base class of every HalfFold error."""


class ConfigError(HalfFoldError, ValueError):
    """A configuration value, keyword argument or reset option is invalid.

    Attributes:
        field: the offending argument or dotted config field (e.g. ``"cloth.elastic"``), if known.
        reason: what is allowed, if known.
    """

    def __init__(self, message: str, *, field: str | None = None, reason: str | None = None) -> None:
        super().__init__(message)
        self.field = field
        self.reason = reason


class ActionError(HalfFoldError, ValueError):
    """An action is not finite or has the wrong shape.

    Attributes:
        index: the offending component (0 = x, 1 = y, 2 = z), if known.
    """

    def __init__(self, message: str, *, index: int | None = None) -> None:
        super().__init__(message)
        self.index = index


class EpisodeOverError(HalfFoldError, RuntimeError):
    """``step`` was called after the episode ended: call ``reset()`` first."""


class SnapshotError(HalfFoldError, ValueError):
    """A saved state does not belong to this environment (other config or simulator version)."""


class InternalError(HalfFoldError, RuntimeError):
    """The simulator panicked. This is a bug in HalfFold: please report it with the message."""
