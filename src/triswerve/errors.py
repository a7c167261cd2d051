"""Exception hierarchy: every user-facing failure is a named subclass of a built-in.

Library callers can keep catching ``ValueError`` / ``RuntimeError`` as usual, or catch
:class:`TriswerveError` for anything triswerve refuses on purpose.  These classes carry
no exit statuses: the command line maps them (:mod:`triswerve.cli.exits`).

Which class a mistake raises:

* :class:`ConfigError`: a setting, option or argument (a robot, tracker, plant, planner,
  fault or export setting; a value type built with mismatched parts);
* :class:`TrajectoryError`: a reference trajectory or path (built-in name, CSV, Choreo
  file, or a :class:`~triswerve.reference.trajectory.Trajectory` built in Python);
* :class:`MapError`: a map;
* :class:`LogError`: a recorded pose log or run log that cannot be evaluated;
* :class:`PlanningError` (and its subclasses): the planner could not produce a path;
* :class:`VideoUnavailable`, :class:`BuildError`: this machine cannot render a video or
  build the C library.

Programming errors (calling ``step`` before ``reset``, a fault class without a parser)
stay built-in exceptions.
"""

from __future__ import annotations


class TriswerveError(Exception):
    """Base class of every error triswerve raises on purpose."""


class ConfigError(TriswerveError, ValueError):
    """A setting (config or robot file field, option, argument) is missing, malformed, out
    of range or inconsistent with another."""


class TrajectoryError(TriswerveError, ValueError):
    """A trajectory or path (built-in name, CSV, or built in Python) is unknown or
    malformed."""


class MapError(TriswerveError, ValueError):
    """A map file is malformed (bad obstacle, out-of-bounds shape, ...)."""


class LogError(TriswerveError, ValueError):
    """A recorded pose log cannot be evaluated (bad columns, times, gaps)."""


class PlanningError(TriswerveError, RuntimeError):
    """The planner could not produce a path; subclasses say why."""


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


class VideoUnavailable(TriswerveError, RuntimeError):
    """A video cannot be made here: no OpenGL backend, no MP4 encoder, or a bad suffix."""


class BuildError(TriswerveError, RuntimeError):
    """A C build failed (compiler missing or an error: the message says which)."""
