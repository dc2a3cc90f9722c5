"""HalfFold's exceptions, defined once here and built into ``halffold._core`` when it loads
(the native module raises them itself); ``halffold`` and ``halffold.exceptions`` re-export them.

Errors about a value you passed are also :class:`ValueError`,
so ``except ValueError`` keeps working; an ended episode is also a :class:`RuntimeError`.

=========================  ==========================  =========================================
exception                  also a                      raised when
=========================  ==========================  =========================================
:class:`ConfigError`       ``ValueError``              a config value, kwarg or reset option is
                                                       out of range or unknown (``field`` names it)
:class:`ActionError`       ``ValueError``              an action is NaN/inf or of the wrong shape
:class:`EpisodeOverError`  ``RuntimeError``            ``step`` after the episode has ended
:class:`SnapshotError`     ``ValueError``              a state does not belong to this env
:class:`PlannerError`      ``RuntimeError``            a planner is used out of order
:class:`InternalError`     ``RuntimeError``            the simulator panicked (a bug: please report)
=========================  ==========================  =========================================
"""

__all__ = [
    "HalfFoldError",
    "ConfigError",
    "ActionError",
    "EpisodeOverError",
    "SnapshotError",
    "PlannerError",
    "InternalError",
]


class HalfFoldError(Exception):
    """Base class of every HalfFold error.

    Attributes:
        env: the index of the env of a vector env the error happened in, if any.
    """

    env: "int | None" = None


class ConfigError(HalfFoldError, ValueError):
    """A configuration value, keyword argument or reset option is invalid.

    Attributes:
        field: the offending argument or dotted config field (e.g. ``"cloth.elastic"``), if known.
        reason: what is allowed, if known.
    """

    def __init__(self, message: str, *, field: "str | None" = None, reason: "str | None" = None) -> None:
        super().__init__(message)
        self.field = field
        self.reason = reason


class ActionError(HalfFoldError, ValueError):
    """An action is not finite or has the wrong shape.

    Attributes:
        index: the offending component (0 = x, 1 = y, 2 = z), if known.
    """

    def __init__(self, message: str, *, index: "int | None" = None) -> None:
        super().__init__(message)
        self.index = index


class EpisodeOverError(HalfFoldError, RuntimeError):
    """``step`` was called after the episode ended: call ``reset()`` first."""


class SnapshotError(HalfFoldError, ValueError):
    """A saved state does not belong to this environment (other config or simulator version)."""


class PlannerError(HalfFoldError, RuntimeError):
    """A planner was used out of order (e.g. ``tell`` without a pending ``ask``)."""


class InternalError(HalfFoldError, RuntimeError):
    """The simulator panicked. This is a bug in HalfFold: please report it with the message."""


for _name in __all__:
    globals()[_name].__module__ = "halffold"
