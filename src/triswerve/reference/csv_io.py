"""Reading and writing trajectories as CSV.

Accepted input (a header row first; fields separated by commas or whitespace; blank
lines and lines starting with ``#`` are skipped; extra columns are ignored, so a written
``trajectory.csv`` loads back; see :mod:`triswerve.tables`):

* ``t,x,y,theta``: a time-stamped trajectory [s, m, m, rad].  Resampled every ``dt``
  from its first time (a cubic interpolating spline of x, y and the unwrapped heading),
  controls taken as the exact SE(2) twists between samples; samples past the last time
  are not extrapolated.
* ``x,y`` or ``x,y,theta``: a path [m, m, rad], time-parametrised within the robot's
  limits (:func:`~triswerve.reference.parametrise.trajectory_from_path`); ``theta``
  becomes the user-given heading.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline, CubicHermiteSpline, make_interp_spline

from triswerve.bounds import MAX_SAMPLES, check_size
from triswerve.errors import TrajectoryError
from triswerve.geometry import se2_log_step, world_to_body
from triswerve.io import ProgressFn, no_progress, write_csv
from triswerve.reference.checks import sample_usage
from triswerve.reference.parametrise import check_dt, trajectory_from_path
from triswerve.reference.path import arc_length, curvature, distinct_mask, fit_path
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.tables import parse_number, read_rows, read_text
from triswerve.types import DEFAULT_DT, FloatArray

TRAJECTORY_COLUMNS = ("t", "x", "y", "theta", "vx", "vy", "omega", "kappa")
"""Columns of a written trajectory: time [s], pose in {W} [m, m, rad], body twist in {B}
[m/s, m/s, rad/s], path curvature [1/m]."""

_EXPECTED = "a header 't,x,y,theta' (time-stamped) or 'x,y[,theta]' (a path)"


def write_trajectory_csv(path: str | Path, traj: Trajectory) -> None:
    """Write ``traj`` as CSV with :data:`TRAJECTORY_COLUMNS` (atomically)."""
    rows = np.column_stack([traj.t, traj.states, traj.controls, traj.kappa])
    write_csv(path, TRAJECTORY_COLUMNS, rows, fmt="%.12g")


def read_table(path: str | Path) -> tuple[list[str], FloatArray, list[int]]:
    """Parse a numeric CSV with a header.

    Returns
    -------
    columns : list of str
        Lower-cased, stripped header names.
    data : array (R, C)
        Finite values.
    lines : list of int
        1-based line number of each data row.

    Raises
    ------
    TrajectoryError
        Naming the file, the line and what was expected.
    """
    p = Path(path)
    header, header_line, body = read_rows(read_text(p, TrajectoryError), str(p),
                                          TrajectoryError, f"{_EXPECTED} and data rows")
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, fields in body:
        if len(fields) != len(header):
            raise TrajectoryError(
                f"{p}:{lineno}: expected {len(header)} values ({','.join(header)}), "
                f"got {len(fields)}"
            )
        row = []
        for name, field in zip(header, fields, strict=True):
            try:
                v = parse_number(field)
            except ValueError:
                raise TrajectoryError(
                    f"{p}:{lineno}: column '{name}': expected a number, got '{field}'"
                ) from None
            if not math.isfinite(v):
                raise TrajectoryError(
                    f"{p}:{lineno}: column '{name}': expected a finite number, got '{field}'"
                )
            row.append(v)
        rows.append(row)
        lines.append(lineno)
    if not rows:
        raise TrajectoryError(
            f"{p}: no data rows after the header on line {header_line}: expected at least 2"
        )
    return header, np.array(rows, dtype=float), lines


def _column(columns: list[str], name: str) -> int:
    return columns.index(name)


def trajectory_from_samples(
    t: FloatArray, poses: FloatArray, *, dt: float = DEFAULT_DT, name: str = "samples",
    curvature_window: float = 0.0, rates: FloatArray | None = None,
) -> Trajectory:
    """Resample time-stamped poses every ``dt`` into a :class:`Trajectory`.

    Parameters
    ----------
    t : array (R,)
        Strictly increasing times [s].
    poses : array (R, 3)
        Poses [x, y, theta] in {W} [m, m, rad]; headings may be wrapped.
    dt : float
        Sample period [s].
    curvature_window : float
        Smoothing window [m] (:func:`~triswerve.reference.path.smooth_points`) of the
        path fitted through the samples for ``kappa``; the poses are kept as given.
    rates : array (R, 3), optional
        The poses' time derivatives [m/s, m/s, rad/s] in {W} (a planner's velocities):
        the samples are joined by cubic Hermite segments that match them, instead of an
        interpolating spline through the poses alone.
    """
    dt = check_dt(dt)
    q = np.array(poses, dtype=float)
    q[:, 2] = np.unwrap(q[:, 2])
    k = min(3, len(t) - 1)
    span = float(t[-1] - t[0])
    n = check_size(
        np.floor(span / dt + 1e-9), MAX_SAMPLES, f"{name}: samples at dt = {dt} s over "
        f"{span:.6g} s", TrajectoryError,
        "are the times in seconds (not ms, us or ns)?" if span > 1e5 else "use a larger dt",
    )
    if n < 1:
        raise TrajectoryError(
            f"{name}: lasts {t[-1] - t[0]:.6g} s, expected at least one period dt = {dt} s"
        )
    rel = t - t[0]
    if np.any(np.diff(rel) <= 0):  # increasing times that round together (1e30 s + 0.1 s)
        i = int(np.argmax(np.diff(rel) <= 0)) + 1
        raise TrajectoryError(f"{name}: times {t[i - 1]:.17g} and {t[i]:.17g} s are too far "
                              "from the first time to tell apart; expected seconds")
    spline: CubicHermiteSpline | BSpline
    if rates is not None:
        spline = CubicHermiteSpline(rel, q, np.asarray(rates, dtype=float), axis=0)
    else:
        spline = make_interp_spline(rel, q, k=k, axis=0)
    ts = np.arange(n + 1, dtype=np.float64) * dt
    states = np.asarray(spline(ts), dtype=float)
    controls = np.empty_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    controls[-1] = world_to_body(states[-1, 2], np.asarray(spline(ts[-1], 1)))
    kappa = _sample_curvature(states[:, :2], curvature_window)
    return Trajectory(t=ts, states=states, controls=controls, kappa=kappa,
                      s=arc_length(states[:, :2]), dt=dt, name=name)


def _sample_curvature(xy: FloatArray, window: float) -> FloatArray:
    """Curvature at each sample: that of the path spline through the distinct samples
    (as for paths); a sample repeating a position (the robot at rest or turning in
    place) gets the curvature of that position.  With a smoothing window, the local
    circle fit's curvature at each sample instead (smoothing thins the points, so the
    spline through them has no node per sample)."""
    keep = distinct_mask(xy)
    if int(np.sum(keep)) < 2:
        return np.zeros(len(xy))
    if window > 0.0:
        return curvature(xy[keep], window=window)[np.cumsum(keep) - 1]
    geometry = fit_path(xy[keep])
    return np.asarray(geometry.curvature(geometry.point_s), dtype=float)[np.cumsum(keep) - 1]


DENSE_SPACING = 5e-3
"""Median point spacing [m] below which a CSV's points are smoothed by default: closer
points carry no shape the 5 mm speed-profile grid could follow, but their rounding does
(a 1e6-point circle of radius 3 m written to the micrometre had curvature spikes of
1e4 m^-1 where the true curvature is 0.33)."""
AUTO_SMOOTHING = 0.01
"""Smoothing window [m] used for dense points (:data:`DENSE_SPACING`) when none is given:
micrometre rounding then leaves ~3e-3 m^-1 of curvature noise."""


def default_smoothing(xy: FloatArray) -> float:
    """:data:`AUTO_SMOOTHING` for points denser than :data:`DENSE_SPACING`, else 0."""
    gaps = np.hypot(*np.diff(xy, axis=0).T)
    gaps = gaps[gaps > 0]
    return AUTO_SMOOTHING if len(gaps) and float(np.median(gaps)) < DENSE_SPACING else 0.0


def load_trajectory_csv(
    path: str | Path, params: RobotParams, *, speed: float | None = None, dt: float = DEFAULT_DT,
    smoothing: float | None = None, retime: bool = False, progress: ProgressFn | None = None,
) -> Trajectory:
    """Load a CSV trajectory or path (see the module docstring).

    ``speed`` caps a path's speed profile; for a time-stamped file, whose times fix the
    speed, it is an error.  ``smoothing`` [m] is the local-fit window for noisy points
    (None: :func:`default_smoothing` for a path, 0 for a time-stamped file, whose poses
    are kept as given and whose curvature a window only smooths).  A time-stamped file must
    stay within the robot's limits (:func:`check_timed_limits`); with ``retime`` its
    times are dropped and its poses time-parametrised as a path with per-point headings.
    ``progress`` is called ``(done, 4, stage)`` as a path is read, fitted, profiled and
    sampled.
    """
    p = Path(path)
    report = progress or no_progress
    columns, data, lines = read_table(p)
    report(1, 4, f"{len(lines)} rows read")
    timed = _is_timed(p, columns)
    xy = data[:, [_column(columns, "x"), _column(columns, "y")]]
    if timed:
        if speed is not None:
            raise TrajectoryError(
                f"{p}: a time-stamped trajectory's times fix its speed; --speed applies only "
                "to paths (x,y[,theta])"
            )
        return _timed_trajectory(p, params, columns, data, lines, dt=dt, smoothing=smoothing,
                                 retime=retime)
    distinct = np.unique(xy, axis=0).shape[0]
    if distinct < 2:
        raise TrajectoryError(f"{p}: expected at least 2 distinct points (x, y), got {distinct}")
    if smoothing is None:
        smoothing = default_smoothing(xy)
    heading: str | FloatArray = "tangent"
    if "theta" in columns:
        heading = data[:, _column(columns, "theta")]
        _check_radians(p, heading, lines)
    try:
        return trajectory_from_path(params, xy, heading=heading, speed=speed, dt=dt,
                                    name=str(p), smoothing=smoothing,
                                    progress=lambda d, t, w: report(1 + d, 1 + t, w))
    except TrajectoryError as e:
        if str(e).startswith(str(p)):
            raise
        raise TrajectoryError(f"{p}: {e}") from None


def _is_timed(p: Path, columns: list[str]) -> bool:
    """Whether the header is a time-stamped trajectory's (t,x,y,theta) rather than a
    path's (x,y[,theta]); anything else is a TrajectoryError naming the file."""
    if len(set(columns)) != len(columns):
        dup = next(c for c in columns if columns.count(c) > 1)
        raise TrajectoryError(f"{p}: column '{dup}' appears twice in the header")
    timed = all(c in columns for c in ("t", "x", "y", "theta"))
    if "t" in columns and not timed and "x" in columns and "y" in columns:
        raise TrajectoryError(
            f"{p}: column 't' without 'theta': a time-stamped trajectory needs "
            "t,x,y,theta; for a path give x,y[,theta] (without t)"
        )
    if not timed and not ("x" in columns and "y" in columns):
        missing = [c for c in ("x", "y") if c not in columns]
        raise TrajectoryError(
            f"{p}: missing column{'s' if len(missing) > 1 else ''} {','.join(missing)}: "
            f"expected {_EXPECTED}, got '{','.join(columns)}'"
        )
    return timed


def _timed_trajectory(p: Path, params: RobotParams, columns: list[str], data: FloatArray,
                      lines: list[int], *, dt: float, smoothing: float | None,
                      retime: bool) -> Trajectory:
    """A time-stamped file's trajectory: resampled at ``dt`` and checked against the
    limits, or (``retime``) its poses time-parametrised as a path."""
    xy = data[:, [_column(columns, "x"), _column(columns, "y")]]
    t = data[:, _column(columns, "t")]
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise TrajectoryError(
            f"{p}:{lines[i]}: column 't': expected increasing time, got {t[i]:g} after "
            f"{t[i - 1]:g} (line {lines[i - 1]})"
        )
    theta = data[:, _column(columns, "theta")]
    _check_radians(p, theta, lines)
    poses = np.column_stack([xy, theta])
    if retime:
        return _retimed(p, params, xy, theta, dt,
                        default_smoothing(xy) if smoothing is None else smoothing)
    distinct = np.unique(poses, axis=0).shape[0]
    if distinct < 2:
        raise TrajectoryError(
            f"{p}: expected at least 2 distinct poses (x, y, theta), got {distinct}"
        )
    traj = trajectory_from_samples(t, poses, dt=dt, name=str(p),
                                   curvature_window=smoothing or 0.0)
    check_timed_limits(p, traj, params, t, lines)
    return traj


def _check_radians(p: Path, theta: FloatArray, lines: list[int]) -> None:
    """Headings that look like degrees: beyond a full turn, and either starting beyond
    it, jumping by more than pi between rows, or all whole numbers.  (Radians past a
    full turn are fine when reached by small steps: a robot spinning several times.)"""
    big = np.abs(theta) > 2.0 * math.pi * 1.01
    if not np.any(big):
        return
    steps = np.abs(np.diff(theta))
    whole = len(np.unique(theta)) >= 3 and bool(np.all(theta == np.round(theta)))
    if big[0] or np.any(steps > math.pi) or whole:
        i = int(np.argmax(big))
        raise TrajectoryError(
            f"{p}:{lines[i]}: column 'theta': {theta[i]:g} looks like degrees; expected "
            "radians (multiply degrees by pi/180)"
        )


TIMED_TOLERANCE = 0.01
"""How far a time-stamped trajectory may exceed a limit before it is refused [1]."""


def check_timed_limits(p: Path, traj: Trajectory, params: RobotParams, t: FloatArray,
                       lines: list[int]) -> None:
    """Refuse a time-stamped trajectory that exceeds one of the robot's limits (by more
    than :data:`TIMED_TOLERANCE`), naming the first input line where it does; its times
    are the user's, so the whole limit applies, not the profile's headroom.  Measured on
    the resampled poses: speeds and wheel quantities as :func:`sample_usage`, the body's
    acceleration in {W} (tangential and centripetal) and its lateral part."""
    per = sample_usage(params, traj)
    # Accelerations of the samples in {W}: v^2 kappa is unreliable where the robot stops
    # (a spline through nearly repeated points has huge curvature), so the body's
    # acceleration is the norm of the world velocity's change and the lateral part its
    # component across the velocity.
    lim = params.limits
    vel = np.diff(traj.states[:, :2], axis=0) / traj.dt
    if len(vel) >= 2:
        acc = np.diff(vel, axis=0) / traj.dt
        mid = 0.5 * (vel[1:] + vel[:-1])
        speed = np.hypot(mid[:, 0], mid[:, 1])
        cross = np.abs(mid[:, 0] * acc[:, 1] - mid[:, 1] * acc[:, 0])
        lateral = np.where(speed > 1e-6, cross / np.maximum(speed, 1e-6), 0.0)
        pad = np.zeros(len(traj))
        per["body_accel"] = pad.copy()
        per["body_accel"][1:-1] = np.hypot(acc[:, 0], acc[:, 1]) / lim.max_body_accel
        per["lateral_accel"] = pad
        per["lateral_accel"][1:-1] = lateral / lim.max_lateral_accel
    names = {"body_speed": "body speed", "lateral_accel": "lateral acceleration",
             "yaw_rate": "yaw rate", "wheel_speed": "wheel speed",
             "body_accel": "body acceleration", "yaw_accel": "yaw acceleration",
             "wheel_accel": "wheel acceleration"}
    first = None
    for key, ratio in per.items():
        over = np.flatnonzero(ratio > 1.0 + TIMED_TOLERANCE)
        if len(over) and (first is None or over[0] < first[0]):
            first = (int(over[0]), key, float(ratio[over[0]]))
    if first is None:
        return
    k, key, worst = first
    row = min(int(np.searchsorted(t - t[0], traj.t[k], side="left")), len(t) - 1)
    raise TrajectoryError(
        f"{p}:{lines[row]}: the trajectory's {names[key]} reaches {worst:.2f} times the "
        f"robot's limit near t = {t[row]:g} s; slow it down, or pass --retime to time the "
        "poses within the limits"
    )


def _retimed(p: Path, params: RobotParams, xy: FloatArray, theta: FloatArray, dt: float,
             smoothing: float) -> Trajectory:
    """The poses of a time-stamped file as a path with per-point headings (times
    dropped), time-parametrised within the robot's limits."""
    try:
        return trajectory_from_path(params, xy, heading=theta, dt=dt, name=str(p),
                                    smoothing=smoothing)
    except TrajectoryError as e:
        raise TrajectoryError(f"{p}: --retime: {e}") from None

