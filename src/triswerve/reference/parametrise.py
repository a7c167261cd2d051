"""From a path to a time-stamped :class:`Trajectory` the discrete model reproduces exactly.

Pipeline: fit the path (:func:`~triswerve.reference.path.fit_path`), sample it every
``spacing`` metres (bisecting where the tangent or heading turns sharply, see
:func:`arc_grid`), choose the heading and the speed profile on that grid, integrate
time along it (speed is piecewise linear in time between grid nodes: constant
acceleration in ``v^2``), sample every ``dt``, and take each control as the exact SE(2)
twist from one sampled pose to the next (:func:`~triswerve.geometry.se2_log_step`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from triswerve.bounds import MAX_GRID_NODES, MAX_SAMPLES, check_size
from triswerve.errors import TrajectoryError
from triswerve.geometry import se2_log_step, world_to_body
from triswerve.io import ProgressFn, no_progress
from triswerve.reference.checks import headroom_excess
from triswerve.reference.heading import HeadingProfile, resolve_heading
from triswerve.reference.path import PathGeometry, fit_path
from triswerve.reference.speed_profile import SpeedProfile, speed_profile
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, FloatArray

DEFAULT_SPACING = 0.005
"""Arc-length grid of the speed profile [m]: three nodes per 10 ms step at 1.5 m/s."""


def check_dt(dt: float) -> float:
    """Validate a sample period [s]."""
    if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
        raise TrajectoryError(f"dt: expected a positive number [s], got {dt!r}")
    return float(dt)


def time_samples(profile: SpeedProfile, dt: float) -> tuple[FloatArray, float]:
    """Arc length at every ``dt`` along a speed profile, ending exactly at the end.

    Time runs along the profile with constant acceleration between grid nodes.  The
    whole profile is slowed uniformly by the factor returned (<= 1, so no limit is
    exceeded: speeds scale by it, accelerations by its square) so that the duration is
    a whole number of periods.

    Returns
    -------
    s : array (K,)
        Arc length at t = 0, dt, 2 dt, ... [m].
    scale : float
        Speed factor applied to the profile [1].
    """
    s_n, v = profile.s, profile.v
    ds = np.diff(s_n)
    vsum = v[:-1] + v[1:]
    if np.any(vsum <= 0):
        i = int(np.argmax(vsum <= 0))
        raise TrajectoryError(
            f"the limits leave no speed to move at s = {s_n[i]:.3f} m: the heading turns "
            "there faster than the robot may while moving (e.g. a tangent heading at a cusp, "
            "where the path reverses); give a fixed or per-point heading, or split the path"
        )
    seg_t = 2.0 * ds / vsum
    t_n = np.concatenate([[0.0], np.cumsum(seg_t)])
    total = float(t_n[-1])
    n = max(check_size(np.ceil(total / dt - 1e-9), MAX_SAMPLES,
                       f"samples at dt = {dt} s over the profile's {total:.6g} s",
                       TrajectoryError, "check the robot's limits and the path's units, or smooth "
                       "the path (--smooth)"), 1)
    scale = total / (n * dt)
    tau = np.arange(n + 1) * dt * scale
    idx = np.clip(np.searchsorted(t_n, tau, side="right") - 1, 0, len(s_n) - 2)
    acc = (v[idx + 1] ** 2 - v[idx] ** 2) / (2.0 * ds[idx])
    dtau = tau - t_n[idx]
    s = s_n[idx] + v[idx] * dtau + 0.5 * acc * dtau**2
    s = np.clip(s, s_n[idx], s_n[idx + 1])
    s[-1] = s_n[-1]
    return np.maximum.accumulate(s), scale


def trajectory_from_profile(
    geometry: PathGeometry,
    heading: HeadingProfile,
    profile: SpeedProfile,
    dt: float,
    name: str,
) -> Trajectory:
    """Sample a path, heading and speed profile every ``dt`` into a :class:`Trajectory`."""
    dt = check_dt(dt)
    s, scale = time_samples(profile, dt)
    xy = geometry.position(s)
    th = heading.at(geometry, s)
    states = np.column_stack([xy, th])
    controls = np.empty_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    # The last control is the twist at the end of the path (zero when ending at rest).
    v_end = float(profile.v[-1]) * scale
    phi_end = float(geometry.tangent_angle(s[-1:])[0])
    h = min(1e-4, geometry.length / 4)
    dth_end = float(np.diff(heading.at(geometry, np.array([s[-1] - h, s[-1]])))[0] / h)
    world = np.array([v_end * np.cos(phi_end), v_end * np.sin(phi_end), v_end * dth_end])
    controls[-1] = world_to_body(th[-1], world)
    t = np.arange(len(s), dtype=np.float64) * dt
    return Trajectory(t=t, states=states, controls=controls, kappa=geometry.curvature(s),
                      s=s, dt=dt, name=name)


_MAX_TURN_PER_NODE = 0.1
"""Largest change of tangent or heading between grid nodes [rad] before refining."""


def arc_grid(geometry: PathGeometry, heading: HeadingProfile, spacing: float) -> FloatArray:
    """Arc-length grid for the speed profile [m]: uniform ``spacing``, bisected where the
    tangent or the heading turns by more than 0.1 rad between nodes.

    Refinement resolves what a uniform grid can step over: a cusp (the path reverses;
    the curvature is unbounded at one point, so the robot must stop there) or a tight
    turn of the heading.  At most 40 bisections (5 mm / 2^40 ~ 5e-15 m).
    """
    what = f"speed-profile grid nodes ({spacing:g} m apart along {geometry.length:.6g} m)"
    n = max(check_size(np.ceil(geometry.length / spacing - 1e-9), MAX_GRID_NODES, what,
                       TrajectoryError, "is the path in metres?"), 2)
    s = np.linspace(0.0, geometry.length, n + 1)
    for _ in range(40):
        turn = np.maximum(np.abs(np.diff(geometry.tangent_angle(s))),
                          np.abs(np.diff(heading.at(geometry, s))))
        split = (turn > _MAX_TURN_PER_NODE) & (np.diff(s) > 1e-12)
        if not np.any(split):
            break
        check_size(len(s) + int(np.sum(split)), MAX_GRID_NODES, what, TrajectoryError,
                   "the path turns sharply too often; smooth it (--smooth) or thin it")
        s = np.sort(np.concatenate([s, 0.5 * (s[:-1] + s[1:])[split]]))
    return s


_CUSP_LENGTH = 0.01
"""A tangent turning by more than pi/2 within this arc length [m] counts as a cusp."""


def _reject_cusps(geometry: PathGeometry, s: FloatArray, name: str) -> None:
    """A tangent heading cannot follow a path that reverses (or turns about a point):
    the body would have to spin in place, which a path-following speed profile cannot
    represent within the yaw-acceleration limit."""
    phi = geometry.tangent_angle(s)
    ahead = np.interp(np.minimum(s + _CUSP_LENGTH, s[-1]), s, phi)
    sharp = np.abs(ahead - phi) > 0.5 * np.pi
    if np.any(sharp):
        sc = float(s[int(np.argmax(sharp))])
        x, y = geometry.position(np.array([sc]))[0]
        raise TrajectoryError(
            f"{name}: the path reverses direction (a cusp) near s = {sc:.3f} m, "
            f"({x:.3f}, {y:.3f}): its tangent turns more than 90 degrees within "
            f"{_CUSP_LENGTH * 100:.0f} cm, so a tangent heading would spin in place there; "
            "give a fixed or per-point heading, or split the path at the cusp"
        )


def trajectory_from_path(
    params: RobotParams,
    xy: ArrayLike,
    *,
    heading: HeadingProfile | str | float | ArrayLike = "tangent",
    speed: float | None = None,
    dt: float = DEFAULT_DT,
    name: str = "path",
    smoothing: float = 0.0,
    spacing: float = DEFAULT_SPACING,
    v_start: float = 0.0,
    v_end: float = 0.0,
    progress: ProgressFn | None = None,
) -> Trajectory:
    """Time-parametrise a path into a reference trajectory within the robot's limits.

    Parameters
    ----------
    params : RobotParams
        The robot: its limits bound speed, accelerations, yaw rate and wheel speeds.
    xy : array (M, 2)
        Path points in {W} [m], in travel order (uneven spacing is fine).
    heading : "tangent" | float | array (M,) | HeadingProfile
        ``"tangent"`` (default: body x along the direction of travel), a fixed heading
        [rad], or one heading per point [rad] (e.g. a planner's poses), kept as given.
    speed : float, optional
        Cap on the body speed [m/s] below ``limits.max_body_speed``.
    dt : float
        Sample period [s].
    name : str
        Stored as ``Trajectory.name``.
    smoothing : float
        Arc-length window [m] of the local circle-fit smoother applied to noisy points
        before fitting (:func:`~triswerve.reference.path.smooth_points`); 0 keeps them.
    spacing : float
        Arc-length grid of the speed profile [m].
    v_start, v_end : float
        Speed at the start and the end [m/s] (default: at rest).
    progress : ProgressFn, optional
        Called ``(done, 3, stage)`` after the path fit, the speed profile and the
        sampling (a path of a million points takes tens of seconds).

    Raises
    ------
    TrajectoryError
        Malformed points or headings, fewer than 2 distinct points, bad ``speed``/``dt``.
    """
    dt = check_dt(dt)
    n_points = int(np.shape(xy)[0]) if np.ndim(xy) >= 1 else 0
    profile_h, per_point = resolve_heading(heading, n_points)
    report = progress or no_progress
    geometry = fit_path(xy, per_point, smoothing=smoothing)
    report(1, 3, "path fitted")
    s = arc_grid(geometry, profile_h, spacing)
    if profile_h.mode == "tangent":
        _reject_cusps(geometry, s, name)
    args = (params, s, geometry.tangent_angle(s), profile_h.at(geometry, s),
            geometry.curvature(s))
    prof = speed_profile(*args, speed=speed, v_start=v_start, v_end=v_end)
    report(2, 3, "speed profile")
    traj = trajectory_from_profile(geometry, profile_h, prof, dt, name)
    # The profile holds its limits on the grid; sampled every dt, accelerations can
    # overshoot them (by up to 43 % of the yaw-acceleration headroom on random paths with
    # sharp corners and per-point headings).  Where a sample breaks the promise, lower
    # the speed cap of the grid nodes it spans and build again.
    extra = np.full(len(s), np.inf)
    for _ in range(_REPAIRS):
        excess = headroom_excess(params, traj)
        if float(np.max(excess)) <= 1.0 + HEADROOM_TOLERANCE:
            report(3, 3, "sampled")
            return traj
        bad = np.flatnonzero(excess > 1.0)
        lo = np.searchsorted(s, traj.s[np.maximum(bad - 2, 0)], side="left")
        hi = np.searchsorted(s, traj.s[np.minimum(bad + 2, len(traj) - 1)], side="right")
        factor = np.full(len(s), np.inf)
        for i, j, e in zip(lo, hi, excess[bad], strict=True):
            factor[max(i - 1, 0):j + 1] = np.minimum(factor[max(i - 1, 0):j + 1],
                                                     _REPAIR_MARGIN / np.sqrt(e))
        hit = np.isfinite(factor)
        extra[hit] = np.minimum(extra[hit], prof.v[hit] * factor[hit])
        prof = speed_profile(*args, speed=speed, v_start=v_start, v_end=v_end,
                             extra_cap=extra)
        traj = trajectory_from_profile(geometry, profile_h, prof, dt, name)
    worst = float(np.max(headroom_excess(params, traj)))
    if worst > 1.0 + HEADROOM_TOLERANCE:
        raise TrajectoryError(
            f"{name}: the speed profile still exceeds the robot's limits with headroom by "
            f"{100 * (worst - 1):.1f} % after {_REPAIRS} repairs; smooth the path")
    report(3, 3, "sampled")
    return traj


HEADROOM_TOLERANCE = 0.01
"""How far a path's reference may exceed the headroom it promises [1]: 1 % (of the
reference fraction of each rate and acceleration limit, checked per 10 ms sample)."""
_REPAIRS = 12
"""Rebuilds of the profile with lowered caps before giving up."""
_REPAIR_MARGIN = 0.97
"""A lowered cap aims this much below what the overshoot alone would need."""
