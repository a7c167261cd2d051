"""Exit statuses of the ``triswerve`` command, and the one table that maps errors to them.

The library's exceptions (:mod:`triswerve.errors`) say what went wrong; only the command
line decides which status that is.  :data:`EXIT_STATUS` is searched in order, most
specific class first, so a subclass listed before its base may get its own status.
"""

from __future__ import annotations

from triswerve.errors import (
    BuildError,
    ConfigError,
    LogError,
    MapError,
    PlanningError,
    TrajectoryError,
    TriswerveError,
    VideoUnavailable,
)

EXIT_OK = 0
"""The command did what it was asked."""
EXIT_BAD_INPUT = 2
"""Bad input (a file, field, option or value; argparse's usage errors too), or something
this machine lacks (a video backend, a C compiler), or a file that cannot be read or
written."""
EXIT_PLANNING_FAILED = 3
"""The planner found no path (start or goal in collision or outside the map, no path,
out of budget)."""
EXIT_UNHEALTHY = 4
"""A run that did not complete: safety stop, tip-over, divergence (and, for ``navigate``,
an executed footprint that collided; for ``stress``, any failing case)."""
EXIT_INTERRUPTED = 130
"""Stopped with Ctrl-C (128 + SIGINT, as shells report it)."""

EXIT_STATUS: tuple[tuple[type[Exception], int], ...] = (
    (PlanningError, EXIT_PLANNING_FAILED),
    (ConfigError, EXIT_BAD_INPUT),
    (TrajectoryError, EXIT_BAD_INPUT),
    (MapError, EXIT_BAD_INPUT),
    (LogError, EXIT_BAD_INPUT),
    (VideoUnavailable, EXIT_BAD_INPUT),
    (BuildError, EXIT_BAD_INPUT),
    (TriswerveError, EXIT_BAD_INPUT),
    (OSError, EXIT_BAD_INPUT),
)
"""Exception class -> exit status, most specific first.  An exception of none of these
classes is a bug and reaches the user as a traceback."""

HANDLED: tuple[type[Exception], ...] = tuple(cls for cls, _ in EXIT_STATUS)
"""The classes :func:`triswerve.cli.main` turns into one error line and a status."""


def exit_status(error: BaseException) -> int | None:
    """The exit status for ``error`` (the first matching row of :data:`EXIT_STATUS`), or
    None when it is not one the command handles."""
    for cls, status in EXIT_STATUS:
        if isinstance(error, cls):
            return status
    return None
