"""Reference paths and trajectories: curvature, speed and heading profiles, built-ins.

Entry point: :func:`load_trajectory` (a built-in name or a CSV file).  Paths become
trajectories with :func:`trajectory_from_path`; see :mod:`triswerve.reference.path`
(geometry, curvature), :mod:`~triswerve.reference.speed_profile` (limits),
:mod:`~triswerve.reference.heading` and :mod:`~triswerve.reference.parametrise`.
"""

from triswerve.reference.builtin import BUILTIN_TRAJECTORIES, builtin_trajectory
from triswerve.reference.checks import limit_usage
from triswerve.reference.csv_io import (
    TRAJECTORY_COLUMNS,
    load_trajectory_csv,
    trajectory_from_samples,
    write_trajectory_csv,
)
from triswerve.reference.heading import HeadingProfile
from triswerve.reference.load import load_trajectory
from triswerve.reference.parametrise import trajectory_from_path
from triswerve.reference.path import (
    PathGeometry,
    arc_length,
    curvature,
    fit_path,
    resample_uniform,
    smooth_points,
)
from triswerve.reference.speed_profile import SpeedProfile, speed_profile
from triswerve.reference.trajectory import Trajectory

__all__ = [
    "BUILTIN_TRAJECTORIES",
    "TRAJECTORY_COLUMNS",
    "HeadingProfile",
    "PathGeometry",
    "SpeedProfile",
    "Trajectory",
    "arc_length",
    "builtin_trajectory",
    "curvature",
    "fit_path",
    "limit_usage",
    "load_trajectory",
    "load_trajectory_csv",
    "resample_uniform",
    "smooth_points",
    "speed_profile",
    "trajectory_from_path",
    "trajectory_from_samples",
    "write_trajectory_csv",
]
