"""The one entry point other commands use: a built-in name or a CSV file -> Trajectory."""

from __future__ import annotations

from pathlib import Path

from triswerve.errors import TrajectoryError
from triswerve.io import ProgressFn
from triswerve.reference.builtin import BUILTIN_TRAJECTORIES, builtin_trajectory
from triswerve.reference.csv_io import load_trajectory_csv
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT


def load_trajectory(
    spec: str, params: RobotParams, *, speed: float | None = None, dt: float = DEFAULT_DT,
    smoothing: float | None = None, retime: bool = False, progress: ProgressFn | None = None,
) -> Trajectory:
    """A reference trajectory from a built-in name or a CSV file.

    Parameters
    ----------
    spec : str
        One of :data:`~triswerve.reference.builtin.BUILTIN_TRAJECTORIES`, a path to a
        CSV file (``t,x,y,theta`` or ``x,y[,theta]``, see
        :mod:`triswerve.reference.csv_io`) or a Choreo ``.traj``
        (:mod:`triswerve.reference.choreo`, checked against the robot's limits).
    params : RobotParams
        The robot whose limits the speed profile respects.
    speed : float, optional
        Cap on the body speed [m/s].
    dt : float
        Sample period [s].
    smoothing : float, optional
        Local-fit window [m] for noisy CSV points (0: use them as given; default: 1 cm
        for points closer than 5 mm, else 0, see
        :func:`~triswerve.reference.csv_io.default_smoothing`).
    retime : bool
        For a time-stamped CSV: drop its times and time-parametrise its poses within
        the robot's limits (without it, a file beyond the limits is refused).
    progress : ProgressFn, optional
        For a CSV: called as it is read, fitted, profiled and sampled.

    Raises
    ------
    TrajectoryError
        Unknown name (listing the built-ins), missing or malformed file.
    """
    if spec in BUILTIN_TRAJECTORIES:
        return builtin_trajectory(spec, params, speed=speed, dt=dt)
    path = Path(spec)
    if path.suffix.lower() == ".traj":
        from triswerve.reference.choreo import load_choreo

        if speed is not None:
            raise TrajectoryError(f"{path}: a Choreo trajectory's times fix its speed; "
                                  "--speed applies only to paths")
        return load_choreo(path, params, dt=dt)
    if path.suffix.lower() == ".csv" or path.is_file():
        return load_trajectory_csv(path, params, speed=speed, dt=dt, smoothing=smoothing,
                                   retime=retime, progress=progress)
    raise TrajectoryError(
        f"unknown trajectory '{spec}': expected a built-in ({', '.join(BUILTIN_TRAJECTORIES)}) "
        "or a CSV or Choreo .traj file"
    )
