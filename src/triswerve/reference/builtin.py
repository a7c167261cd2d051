"""Built-in reference trajectories.

* ``straight``: 8.0 m along +x from the origin, heading 0, up to 1.5 m/s (the paper's
  straight-line experiment); an explicit ``speed`` replaces the 1.5 m/s, and the
  robot's ``max_body_speed`` caps both.
* ``circle``: one counter-clockwise lap of radius 1.0 m starting at the origin heading
  +x (centre (0, 1)); kappa = 1 m^-1, so the 2 m/s^2 lateral limit caps it at 1.41 m/s.
* ``figure-eight``: one loop of the lemniscate of Bernoulli
  ``x = a cos t / (1 + sin^2 t)``, ``y = a sin t cos t / (1 + sin^2 t)``,
  t from -pi/2 to 3 pi/2, a = 1.0 m: 2.0 m x 0.71 m, starting at the crossing (the
  origin) heading -45 degrees into the right lobe (counter-clockwise).  Its curvature is
  3 r / a^2 (r the distance from the origin): 0 at the crossing, 3 m^-1 at the tips, so
  the lateral-acceleration limit shapes the speed.  (The lemniscate of Gerono was not
  used: its curvature peaks at 4.8/a off the tips.)
* ``complex``: the paper's curve, planned and smoothed by
  :mod:`triswerve.planning.builtin` on the built-in map, with the planner's headings
  (its points lightly smoothed, see :data:`COMPLEX_SMOOTHING`).

All start and end at rest; headings are tangent-aligned except for ``complex``.
"""

from __future__ import annotations

import numpy as np

from triswerve.errors import TrajectoryError
from triswerve.reference.parametrise import trajectory_from_path
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, FloatArray

BUILTIN_TRAJECTORIES: tuple[str, ...] = ("straight", "circle", "figure-eight", "complex")
"""Names accepted by :func:`builtin_trajectory`."""

STRAIGHT_LENGTH = 8.0
"""Length of ``straight`` [m] (paper §4)."""
STRAIGHT_SPEED = 1.5
"""Top speed of ``straight`` [m/s] (paper §4)."""
CIRCLE_RADIUS = 1.0
"""Radius of ``circle`` [m]."""
FIGURE_EIGHT_A = 1.0
"""Half-width a of ``figure-eight`` [m] (the curve spans 2a x a / sqrt 2)."""
COMPLEX_SMOOTHING = 0.01
"""Local-fit window [m] applied to the planner's points for ``complex``.  Its dense
points (2-9 mm apart) carry micrometre kinks where its segments join; an interpolating
cubic through them rang to curvature spikes of 5.7 m^-1 (the points' own circle-fit
curvature peaks at 4.15) and broke the lateral limit by 42 %.  A 1 cm window removes
them while the path moves by less than 0.05 mm and the headings by 2e-4 rad."""
_DENSE = 2001
"""Samples of the analytic curves (spline-interpolated afterwards; error ~1e-12 m)."""


def circle_points(radius: float = CIRCLE_RADIUS, n: int = _DENSE) -> FloatArray:
    """One counter-clockwise lap from the origin, heading +x, centre (0, radius) [m]."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    return np.column_stack([radius * np.sin(a), radius * (1.0 - np.cos(a))])


def figure_eight_points(a: float = FIGURE_EIGHT_A, n: int = _DENSE) -> FloatArray:
    """One loop of the lemniscate of Bernoulli from the origin [m]."""
    t = np.linspace(-0.5 * np.pi, 1.5 * np.pi, n)
    d = 1.0 + np.sin(t) ** 2
    return np.column_stack([a * np.cos(t) / d, a * np.sin(t) * np.cos(t) / d])


def _complex_poses(params: RobotParams) -> FloatArray:
    try:
        from triswerve.planning.builtin import complex_path_poses
    except ImportError as e:
        raise TrajectoryError(
            f"trajectory 'complex' needs the planner (triswerve.planning.builtin), which "
            f"is not available: {e}"
        ) from None
    poses = np.asarray(complex_path_poses(params), dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise TrajectoryError(
            f"trajectory 'complex': the planner returned shape {poses.shape}, expected (M, 3)"
        )
    return poses


def builtin_trajectory(
    name: str, params: RobotParams, *, speed: float | None = None, dt: float = DEFAULT_DT
) -> Trajectory:
    """A built-in trajectory (see the module docstring) for ``params``' limits.

    Raises
    ------
    TrajectoryError
        Unknown name (the message lists the built-ins), or ``complex`` without the planner.
    """
    if name == "straight":
        cap = STRAIGHT_SPEED if speed is None else speed
        xy = np.array([[0.0, 0.0], [STRAIGHT_LENGTH, 0.0]])
        return trajectory_from_path(params, xy, speed=cap, dt=dt, name=name)
    if name == "circle":
        return trajectory_from_path(params, circle_points(), speed=speed, dt=dt, name=name)
    if name == "figure-eight":
        return trajectory_from_path(params, figure_eight_points(), speed=speed, dt=dt,
                                    name=name)
    if name == "complex":
        poses = _complex_poses(params)
        return trajectory_from_path(params, poses[:, :2], heading=poses[:, 2], speed=speed,
                                    dt=dt, name=name, smoothing=COMPLEX_SMOOTHING)
    raise TrajectoryError(
        f"unknown trajectory '{name}': expected a built-in ({', '.join(BUILTIN_TRAJECTORIES)}) "
        "or a CSV file"
    )
