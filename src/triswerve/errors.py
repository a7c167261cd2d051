"""Exception hierarchy: every user-facing failure is a named subclass of a built-in.

The CLI maps :class:`TriswerveError` subclasses to exit codes and one-line messages;
library callers can keep catching ``ValueError`` / ``LookupError`` as usual.
"""

from __future__ import annotations


class TriswerveError(Exception):
    """Base class of every error triswerve raises on purpose.

    ``exit_code`` is the CLI's exit status for this kind of failure.
    """

    exit_code: int = 2


class ConfigError(TriswerveError, ValueError):
    """A configuration or robot file has a missing, malformed or out-of-range field."""


class TrajectoryError(TriswerveError, ValueError):
    """A trajectory or path (built-in name or CSV) is unknown or malformed."""


class MapError(TriswerveError, ValueError):
    """A map file is malformed (bad obstacle, out-of-bounds shape, ...)."""


class LogError(TriswerveError, ValueError):
    """A recorded pose log cannot be evaluated (bad columns, times, gaps)."""


class PlanningError(TriswerveError, RuntimeError):
    """The planner could not produce a path; subclasses say why."""

    exit_code = 3


class StartOccupied(PlanningError):
    """The start pose collides with an obstacle or a wall."""


class GoalOccupied(PlanningError):
    """The goal pose collides with an obstacle or a wall."""


class OutsideMap(PlanningError):
    """The start or goal lies outside the map's bounds."""


class NoValidPathCouldBeFound(PlanningError):
    """The search space holds no collision-free path between start and goal."""


class PlannerTimedOut(PlanningError):
    """The planner hit its expansion or time budget before reaching the goal."""
