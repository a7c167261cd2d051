"""From a map to a run: plan for the footprint, time-parametrise, track, check what was driven.

:func:`navigate` is ``triswerve plan`` followed by ``triswerve track --trajectory path.csv
--speed V`` in one call: the planned poses become a reference exactly as a planned
``path.csv`` (``x, y, theta``) does in :func:`~triswerve.reference.load_trajectory` (the
path's points with its headings, time-parametrised within the robot's limits), and the
reference is tracked by :func:`triswerve.tracking.track`.  Then the *executed* footprint,
at every true pose of the run, is checked against the map: the plan was verified
collision-free, but the robot drives the plan only as well as the tracker follows it.

Headroom.  A reference at the robot's full body speed leaves the tracker no speed to
catch up with, and on the ``paper`` map the executed footprint then hit the walls
(measured before the limits were rows of the QP, commit 316366f, kinematic plant:
174 mm lateral error and 46 poses in collision at 1.5 m/s; at 1.2 m/s 7.5 mm and none).
So the reference's body speed is capped by default at ``limits.reference_fraction`` of
``max_body_speed`` — the same fraction the speed profile now keeps by default on every
limit.

A navigation is healthy when the tracking run is healthy (:mod:`triswerve.sim.health`)
*and* no executed pose puts the footprint into an obstacle or a wall.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from triswerve.config import RunConfig
from triswerve.errors import LogError
from triswerve.io import ProgressFn, save_figure, write_csv, write_json
from triswerve.planning.collision import CollisionChecker, footprint_at
from triswerve.planning.maps import Map, PolygonObstacle
from triswerve.planning.planner import PlannedPath, Planner, plan, pose_array
from triswerve.planning.se2_astar import LatticeConfig
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Plant
from triswerve.sim.health import DEFAULT_MAX_DEVIATION_M, RunHealth
from triswerve.tracking import TrackResult, track
from triswerve.types import DEFAULT_DT, FloatArray, JsonObject, Pose

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PLANNER_MARGIN_M = LatticeConfig().margin
"""Clearance the lattice keeps from everything [m]; executed poses closer than this are
counted (not failed): the smoother itself may come to 5 mm."""

PATH_COLUMNS = ("s", "x", "y", "theta", "kappa")
"""Columns of ``path.csv``, as ``triswerve plan`` writes it: arc length [m], pose in {W}
[m, m, rad], curvature [1/m]."""


def reference_speed(params: RobotParams) -> float:
    """Default body-speed cap of a navigation reference [m/s]: ``reference_fraction`` of
    ``max_body_speed`` (see the module docstring)."""
    lim = params.limits
    return float(lim.reference_fraction * lim.max_body_speed)


def trajectory_from_plan(params: RobotParams, path: PlannedPath, *, speed: float | None = None,
                         dt: float = DEFAULT_DT, name: str = "plan") -> Trajectory:
    """The reference for a planned path: its points and headings, time-parametrised.

    The same as loading the plan's ``path.csv`` (``x, y, theta``) with
    :func:`~triswerve.reference.load_trajectory` and the same ``speed``.

    Parameters
    ----------
    params : RobotParams
        The robot whose limits the speed profile respects.
    path : PlannedPath
        The plan.
    speed : float, optional
        Cap on the body speed [m/s] (None: only the robot's limits).
    dt : float
        Sample period [s].
    name : str
        The trajectory's name.
    """
    return path.to_trajectory(params, speed=speed, dt=dt, name=name)


@dataclass(frozen=True)
class ExecutionCheck:
    """The executed footprint against the map: collisions and clearance over a run."""

    t: FloatArray
    """Time of each checked pose [s], shape (K,)."""
    clearance: FloatArray
    """Smallest signed distance of the footprint at each true pose to any obstacle or
    wall [m], shape (K,): exact where >= 0, negative in collision (NaN: non-finite pose)."""
    reference_clearance: FloatArray | None
    """The same for the reference pose at each time [m], shape (K,), if given."""
    in_collision: np.ndarray
    """Whether the footprint overlaps an obstacle or crosses a wall, boolean (K,)
    (touching is not a collision)."""
    collisions: int
    """Poses in collision."""
    first_collision_t_s: float | None
    """Time of the first pose in collision [s]; None if none."""
    min_clearance_m: float | None
    """Smallest clearance of the run [m] (negative: overlap); None without finite poses."""
    min_clearance_index: int | None
    """Step of that pose."""
    min_clearance_pose: tuple[float, float, float] | None
    """That pose ``(x [m], y [m], theta [rad])`` in {W}."""
    nearest: str | None
    """What the footprint is nearest to there (``"obstacle 3 (polygon)"``, ``"the walls"``)."""
    reference_min_clearance_m: float | None
    """Smallest clearance of the reference poses [m], if given."""
    margin_m: float
    """The planner's margin [m] (see :data:`PLANNER_MARGIN_M`)."""
    poses_within_margin: int
    """Executed poses with a clearance below ``margin_m`` (collisions included)."""

    @property
    def collision_free(self) -> bool:
        """True when no executed pose collides."""
        return self.collisions == 0

    @property
    def min_clearance_t_s(self) -> float | None:
        """Time of the pose of least clearance [s]."""
        i = self.min_clearance_index
        return None if i is None else float(self.t[i])

    def as_dict(self) -> JsonObject:
        """JSON-ready scalars (no per-pose arrays)."""
        pose = self.min_clearance_pose
        return {
            "poses_checked": int(np.count_nonzero(np.isfinite(self.clearance))),
            "collisions": self.collisions,
            "collision_free": self.collision_free,
            "first_collision_t_s": self.first_collision_t_s,
            "min_clearance_m": self.min_clearance_m,
            "min_clearance_at": None if pose is None else {
                "t_s": self.min_clearance_t_s, "x_m": pose[0], "y_m": pose[1],
                "theta_rad": pose[2], "nearest": self.nearest},
            "reference_min_clearance_m": self.reference_min_clearance_m,
            "margin_m": self.margin_m,
            "poses_within_margin": self.poses_within_margin,
        }


def _nearest(world_map: Map, checker: CollisionChecker, pose: FloatArray) -> str:
    return checker.describe(int(np.argmin(checker.distances(pose[None])[0])))


def check_execution(world_map: Map, footprint: ArrayLike, t: ArrayLike, poses: ArrayLike, *,
                    reference_poses: ArrayLike | None = None,
                    margin_m: float = PLANNER_MARGIN_M,
                    checker: CollisionChecker | None = None) -> ExecutionCheck:
    """Check the footprint at executed poses against the map.

    Parameters
    ----------
    world_map : Map
        The map.
    footprint : array (M, 2)
        The robot's convex footprint in {B} [m].
    t : array (K,)
        Time of each pose [s].
    poses : array (K, 3)
        Executed (true) poses ``[x, y, theta]`` in {W} [m, m, rad]; non-finite rows are
        skipped (the run's health reports them).
    reference_poses : array (K, 3), optional
        The reference pose at the same times, for comparison.
    margin_m : float
        Clearance below which a pose is counted as within the margin [m].
    checker : CollisionChecker, optional
        A checker already built for this map and footprint.
    """
    checker = checker or CollisionChecker(world_map, footprint)
    tt = np.asarray(t, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(tt) != len(p):
        raise LogError(f"check_execution: {len(tt)} times but {len(p)} poses")
    ok = np.all(np.isfinite(p), axis=1)
    clear = np.full(len(p), np.nan)
    hit = np.zeros(len(p), dtype=bool)
    if ok.any():
        clear[ok] = checker.clearance(p[ok])
        hit[ok] = checker.collides(p[ok])
    ref_clear = None
    if reference_poses is not None:
        r = np.asarray(reference_poses, dtype=float).reshape(-1, 3)
        ref_clear = np.full(len(r), np.nan)
        rok = np.all(np.isfinite(r), axis=1)
        if rok.any():
            ref_clear[rok] = checker.clearance(r[rok])
    idx = int(np.nanargmin(clear)) if ok.any() else None
    hits = np.flatnonzero(hit)
    return ExecutionCheck(
        t=tt, clearance=clear, reference_clearance=ref_clear, in_collision=hit,
        collisions=int(hits.size), first_collision_t_s=float(tt[hits[0]]) if hits.size else None,
        min_clearance_m=None if idx is None else float(clear[idx]), min_clearance_index=idx,
        min_clearance_pose=None if idx is None else (
            float(p[idx, 0]), float(p[idx, 1]), float(p[idx, 2])),
        nearest=None if idx is None else _nearest(world_map, checker, p[idx]),
        reference_min_clearance_m=(float(np.nanmin(ref_clear)) if ref_clear is not None
                                   and np.isfinite(ref_clear).any() else None),
        margin_m=float(margin_m),
        poses_within_margin=int(np.count_nonzero(ok & (np.nan_to_num(clear) < margin_m))),
    )


@dataclass(frozen=True)
class NavigationResult:
    """What one navigation (plan, reference, tracking run, execution check) produced."""

    plan: PlannedPath
    """The collision-free path for the footprint."""
    trajectory: Trajectory
    """The time-parametrised reference tracked."""
    tracking: TrackResult
    """The tracking run: log, metrics, health, summary."""
    execution: ExecutionCheck
    """The executed footprint against the map."""
    healthy: bool
    """True when the run is healthy and no executed pose collides."""
    reasons: tuple[str, ...]
    """One line per thing that went wrong (empty when healthy)."""
    summary: JsonObject
    """The JSON summary ``navigate`` writes (plan, trajectory, tracking, execution)."""


def navigate(world_map: Map, params: RobotParams, start: Pose | ArrayLike,
             goal: Pose | ArrayLike, *,
             planner: str | Planner = "se2", controller: str = "dmpc", model: str | None = None,
             plant: str | Plant = "actuated", config: RunConfig | None = None,
             seed: int | None = 0, max_deviation_m: float = DEFAULT_MAX_DEVIATION_M,
             speed: float | None = None, horizon: int | None = None,
             resolution: float = 0.05, heading_bins: int = 36, dt: float = DEFAULT_DT,
             progress: ProgressFn | None = None) -> NavigationResult:
    """Plan from ``start`` to ``goal`` for the robot's footprint, track the plan, check it.

    Parameters
    ----------
    world_map : Map
        The map (:func:`triswerve.planning.maps.load_map`).
    params : RobotParams
        The robot: footprint for planning and checking, limits for the reference.
    start, goal : Pose or array (3,)
        Poses ``[x, y, theta]`` in {W} [m, m, rad].
    planner : {"se2", "triangulation"} or Planner
        As in :func:`~triswerve.planning.planner.plan`, or a configured planner (a
        :class:`~triswerve.planning.planner.FootprintPlanner` or the user's own) for this
        map and robot (``resolution`` and ``heading_bins`` are then not used).
    controller, model, plant, config, seed, max_deviation_m, horizon
        As in :func:`~triswerve.tracking.track`.
    speed : float, optional
        Cap on the reference's body speed [m/s]; default :func:`reference_speed`.
    resolution, heading_bins
        Lattice spacing [m] and heading bins per turn of the planner.
    dt : float
        Control period [s].
    progress : ProgressFn, optional
        Called with the tracking run's steps (planning takes about a second and reports
        nothing: a failure there is one error line, not a half-written progress line).

    Raises
    ------
    OutsideMap, StartOccupied, GoalOccupied, NoValidPathCouldBeFound, PlannerTimedOut
        When planning fails (exit status 3 in the CLI).
    """
    start, goal = pose_array(start, "start"), pose_array(goal, "goal")
    if isinstance(planner, str):
        path = plan(world_map, params, start, goal, planner=planner, resolution=resolution,
                    heading_bins=heading_bins)
    else:
        path = planner.plan(start, goal)
    cap = reference_speed(params) if speed is None else float(speed)
    traj = trajectory_from_plan(params, path, speed=cap, dt=dt,
                                name=f"{world_map.name} {path.planner} plan")
    run = track(params, traj, controller=controller, plant=plant, model=model, config=config,
                horizon=horizon, seed=seed, max_deviation_m=max_deviation_m,
                progress=progress, meta={"map": world_map.name})
    t0 = time.perf_counter()
    check = check_execution(world_map, params.footprint, run.log.t, run.log.true_pose,
                            reference_poses=run.log.ref_pose)
    check_s = time.perf_counter() - t0
    reasons = list(navigation_reasons(run.health, check))
    summary = _summary(world_map, params, start, goal, path, traj, cap, run, check, check_s)
    summary["healthy"] = not reasons
    summary["reasons"] = reasons
    return NavigationResult(plan=path, trajectory=traj, tracking=run, execution=check,
                            healthy=not reasons, reasons=tuple(reasons), summary=summary)


def navigation_reasons(health: RunHealth, check: ExecutionCheck) -> tuple[str, ...]:
    """Why a navigation failed: the run's health reasons, then the executed footprint's
    collisions (empty: healthy)."""
    reasons = list(health.reasons)
    if check.collisions:
        pose = check.min_clearance_pose or (float("nan"),) * 3
        reasons.append(
            f"executed footprint collides at {check.collisions} poses (first at t = "
            f"{check.first_collision_t_s:.2f} s; least clearance "
            f"{1e3 * (check.min_clearance_m or 0.0):.1f} mm, {check.nearest} at "
            f"({pose[0]:.3f}, {pose[1]:.3f}))")
    return tuple(reasons)


def _summary(world_map: Map, params: RobotParams, start: ArrayLike, goal: ArrayLike,
             path: PlannedPath, traj: Trajectory, cap: float, run: TrackResult,
             check: ExecutionCheck, check_s: float) -> JsonObject:
    return {
        "map": world_map.name,
        "robot": params.name,
        "start": [float(v) for v in np.asarray(start, dtype=float).reshape(3)],
        "goal": [float(v) for v in np.asarray(goal, dtype=float).reshape(3)],
        "plan": path.summary(),
        "trajectory": {
            "name": traj.name,
            "duration_s": traj.duration,
            "steps": len(traj),
            "max_speed_mps": float(np.max(traj.speed)),
            "speed_cap_mps": cap,
            "max_yaw_rate_radps": float(np.max(np.abs(traj.controls[:, 2]))),
        },
        "tracking": run.summary,
        "execution": {**check.as_dict(), "check_time_s": check_s},
    }


# -- outputs ---------------------------------------------------------------------------


def save_navigation(out: str | Path, result: NavigationResult, world_map: Map,
                    params: RobotParams) -> list[Path]:
    """Write ``summary.json``, ``path.csv``, ``log.csv`` and ``navigate.png`` into ``out``
    (each atomically); returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / n for n in ("summary.json", "path.csv", "log.csv", "navigate.png")]
    write_json(files[0], result.summary)
    p = result.plan
    # Round-trip digits (``plan`` writes 9): ``track --trajectory path.csv --speed V``
    # then rebuilds this run's reference bit for bit, and replays the run.
    write_csv(files[1], PATH_COLUMNS, np.column_stack([p.s, p.poses, p.kappa]), fmt="%.17g")
    result.tracking.log.to_csv(files[2])
    save_figure(plot_navigation(result, world_map, params.footprint), files[3], dpi=110)
    return files


def _draw_map(ax: Any, world_map: Map) -> None:
    from matplotlib.patches import Polygon, Rectangle

    xmin, xmax, ymin, ymax = world_map.bounds
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec="k", lw=2))
    for ob in world_map.obstacles:
        v = ob.vertices if isinstance(ob, PolygonObstacle) else ob.boundary(96)
        ax.add_patch(Polygon(v, closed=True, fc="0.55", ec="0.3", lw=0.8))
    ax.set_xlim(xmin - 0.1, xmax + 0.1)
    ax.set_ylim(ymin - 0.1, ymax + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_navigation(result: NavigationResult, world_map: Map, footprint: ArrayLike,
                    every_m: float = 0.5) -> Figure:
    """A matplotlib figure of a navigation (Agg backend; the caller saves it).

    Top: the map, the planned path, the executed path with the footprint every
    ``every_m`` [m] along it, poses in collision filled red, the pose of least clearance
    outlined red and marked.  Bottom: clearance over time [mm], executed and reference,
    with zero and the planner's margin.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    chk, log = result.execution, result.tracking.log
    xmin, xmax, ymin, ymax = world_map.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, (ax, axc) = plt.subplots(2, 1, figsize=(10, 10 * aspect + 3.0),
                                  gridspec_kw={"height_ratios": [10 * aspect, 2.5]})
    _draw_map(ax, world_map)
    fp = np.asarray(footprint, dtype=float)
    pose = np.asarray(log.true_pose, dtype=float)
    fin = np.flatnonzero(np.all(np.isfinite(pose), axis=1))
    if fin.size:
        q = pose[fin]
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(q[:, :2], axis=0).T))])
        picks = np.unique(np.append(np.searchsorted(s, np.arange(0.0, s[-1], every_m)),
                                    len(q) - 1))
        for poly in footprint_at(fp, q[picks]):
            ax.add_patch(Polygon(poly, closed=True, fill=False, ec="tab:green", lw=0.7))
    hits = np.flatnonzero(chk.in_collision)
    if hits.size:  # at most ~40 of them, or a long collision paints the map red
        for poly in footprint_at(fp, pose[hits[:: max(1, hits.size // 40)]]):
            ax.add_patch(Polygon(poly, closed=True, fc="tab:red", ec="tab:red", alpha=0.35,
                                 lw=0.6))
    pp = result.plan.poses
    ax.plot(pp[:, 0], pp[:, 1], "--", color="0.2", lw=1.2, label="planned path")
    ax.plot(pose[:, 0], pose[:, 1], "-", color="tab:blue", lw=1.3, label="executed (true)")
    ax.plot(*pp[0, :2], "o", color="tab:green", label="start")
    ax.plot(*pp[-1, :2], "*", color="tab:red", ms=12, label="goal")
    if chk.min_clearance_pose is not None and chk.min_clearance_m is not None:
        ax.add_patch(Polygon(footprint_at(fp, np.array(chk.min_clearance_pose))[0],
                             closed=True, fill=False, ec="tab:red", lw=1.4))
        ax.plot(*chk.min_clearance_pose[:2], "x", color="tab:red", ms=10, mew=2,
                label=f"least clearance {1e3 * chk.min_clearance_m:.1f} mm")
    verdict = "healthy" if result.healthy else "FAILED"
    ax.set_title(f"map '{world_map.name}', {result.plan.planner}: {result.plan.length_m:.2f} m; "
                 f"{result.tracking.summary['controller']} on {result.tracking.summary['plant']}"
                 f": {chk.collisions} poses in collision, {verdict}")
    ax.legend(loc="upper right", fontsize=8)
    if chk.reference_clearance is not None:
        axc.plot(chk.t, 1e3 * chk.reference_clearance, "--", color="0.2", lw=1.0,
                 label="reference (planned)")
    axc.plot(chk.t, 1e3 * chk.clearance, color="tab:blue", lw=1.0, label="executed")
    axc.axhline(0.0, color="tab:red", lw=0.8)
    axc.axhline(1e3 * chk.margin_m, color="0.5", lw=0.6, ls=":", label="planner margin")
    if chk.min_clearance_t_s is not None and chk.min_clearance_m is not None:
        axc.plot(chk.min_clearance_t_s, 1e3 * chk.min_clearance_m, "x", color="tab:red",
                 ms=8, mew=2)
    # The tight places are what matters: open space above 200 mm is cut off.
    finite = 1e3 * chk.clearance[np.isfinite(chk.clearance)]
    lo = min(-5.0, float(np.min(finite)) - 5.0) if finite.size else -5.0
    hi = min(max(float(np.max(finite)), 50.0), 200.0) if finite.size else 200.0
    axc.set_ylim(lo, hi)
    axc.set_xlabel("t [s]")
    axc.set_ylabel("clearance [mm]")
    axc.grid(True, alpha=0.4)
    axc.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig
