"""Footprint-aware path planning from a start pose to a goal pose.

:class:`FootprintPlanner` is configured once (map, footprint, lattice) and plans as often
as asked, reusing its lattice; :func:`plan` is the one-shot form; :class:`Planner` is the
protocol a user's planner implements.  Two methods share one output: ``"se2"`` (A* on
an (x, y, heading) lattice with exact per-heading footprint checks) and
``"triangulation"`` (the paper's free-space Delaunay triangulation + A* + funnel, with
tangent-aligned headings where they fit).  Both end in the same smoother, whose output
is verified for the real footprint at its poses (<= 1 cm / <= 1 degree apart) and along
the straight segments between them (<= 5 mm / <= 1 degree).  Where the lattice finds no
path, narrow passages are crossed exactly (:mod:`triswerve.planning.passages`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import (
    ConfigError,
    GoalOccupied,
    NoValidPathCouldBeFound,
    OutsideMap,
    StartOccupied,
)
from triswerve.geometry import rotation
from triswerve.planning.collision import CollisionChecker, min_width
from triswerve.planning.maps import Map
from triswerve.planning.passages import bridge_passages
from triswerve.planning.se2_astar import (
    Lattice,
    LatticeConfig,
    build_lattice,
    plan_lattice,
    segments_hit,
)
from triswerve.planning.smoothing import SmoothingConfig, smooth_path
from triswerve.planning.triangulation import (
    FreeSpaceTriangulation,
    find_route,
    triangulate_free_space,
)
from triswerve.reference.parametrise import trajectory_from_path
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, FloatArray, Pose

PLANNERS = ("se2", "triangulation")


@dataclass(frozen=True)
class PlannedPath:
    """A smoothed, verified collision-free path for one robot on one map."""

    poses: FloatArray
    """Poses (M, 3) ``[x, y, theta]`` in {W} [m, m, rad], <= 1 cm and <= 1 degree apart;
    theta is continuous (not wrapped)."""
    s: FloatArray
    """Arc length of (x, y) from the start [m], shape (M,), non-decreasing."""
    kappa: FloatArray
    """Signed curvature of the (x, y) path [1/m], shape (M,)."""
    length_m: float
    """Path length in (x, y) [m]."""
    planning_time_s: float
    """Wall-clock time of the whole plan (search, smoothing, verification) [s]."""
    min_clearance_m: float
    """Smallest exact footprint-to-obstacle/wall distance over the continuous path [m]: at
    the poses and along the straight SE(2) segments between them, sampled at <= 5 mm and
    <= 1 degree.  The smoother keeps it >= ``SmoothingConfig.min_clearance`` (5 mm), or
    half the raw path's clearance where that is tighter."""
    max_curvature_per_m: float
    """Largest |kappa| [1/m]."""
    planner: str
    """Which planner produced it: ``"se2"`` or ``"triangulation"`` (``"triangulation+se2"``
    when the triangulation route could not be verified or smoothed and the lattice took
    over); a user's :class:`Planner` names itself."""

    def to_trajectory(self, params: RobotParams, *, speed: float | None = None,
                      dt: float = DEFAULT_DT, name: str = "plan") -> Trajectory:
        """The time-parametrised reference of this path: its points and headings, with a
        speed profile within the robot's limits (and ``speed`` [m/s], if given), sampled
        every ``dt`` [s] (:func:`~triswerve.reference.parametrise.trajectory_from_path`)."""
        return trajectory_from_path(params, self.poses[:, :2], heading=self.poses[:, 2],
                                    speed=speed, dt=dt, name=name)

    def summary(self) -> dict[str, float | int | str]:
        """The JSON-ready facts of the plan (what ``plan`` and ``navigate`` report)."""
        return {"planner": self.planner, "length_m": self.length_m,
                "planning_time_s": self.planning_time_s,
                "min_clearance_m": self.min_clearance_m,
                "max_curvature_per_m": self.max_curvature_per_m, "n_poses": len(self.s)}


def check_endpoints(world_map: Map, checker: CollisionChecker, start: FloatArray,
                    goal: FloatArray) -> None:
    """Raise OutsideMap / StartOccupied / GoalOccupied for bad start or goal poses."""
    for name, p in (("start", start), ("goal", goal)):
        if not bool(world_map.contains_point(p[:2])[0]):
            xmin, xmax, ymin, ymax = world_map.bounds
            raise OutsideMap(f"{name} ({p[0]:g}, {p[1]:g}) is outside the map {world_map.name!r} "
                             f"(x in [{xmin:g}, {xmax:g}], y in [{ymin:g}, {ymax:g}])")
    for name, p, err in (("start", start, StartOccupied), ("goal", goal, GoalOccupied)):
        d = checker.distances(p[None])[0]
        if d.min() < 0:
            i = int(np.argmin(d))
            what = checker.describe(i)
            raise err(f"{name} pose ({p[0]:g}, {p[1]:g}, {p[2]:g}) puts the footprint into "
                      f"{what} (overlap {-d[i]:.3f} m)")


def _merge_collinear(xy: FloatArray, tol: float = 1e-6) -> FloatArray:
    """Drop polyline vertices that lie on the straight line through their neighbours
    (collapsed funnel portals produce them), so one heading can serve the whole line."""
    keep = [0]
    for i in range(1, len(xy) - 1):
        a, b, c = xy[keep[-1]], xy[i], xy[i + 1]
        u, v = b - a, c - b
        cross = u[0] * v[1] - u[1] * v[0]
        if abs(cross) > tol * np.linalg.norm(u) * np.linalg.norm(v) or float(u @ v) < 0:
            keep.append(i)
    keep.append(len(xy) - 1)
    return xy[keep]


def _triangulation_raw(world_map: Map, footprint: FloatArray, checker: CollisionChecker,
                       start: FloatArray, goal: FloatArray, margin: float,
                       ft: FreeSpaceTriangulation | None = None) -> FloatArray:
    """Pose path from the triangulation route: tangent headings where the footprint fits,
    else a width-feasible heading; every segment and turn checked exactly.

    A width-feasible heading puts the footprint's narrowest width across the segment; as
    the footprint's extent across the segment need not be centred on its origin, such a
    segment may also be shifted sideways so that the extent is centred on the route.
    """
    ft = ft or triangulate_free_space(world_map)
    route = find_route(ft, start[:2], goal[:2], footprint, margin)
    xy = _merge_collinear(route.polyline)
    _, phi_min = min_width(footprint)
    poses = [start.copy()]
    th = float(start[2])
    cur = np.asarray(start[:2], dtype=float)
    for i, b in enumerate(xy[1:]):
        d = b - cur
        if np.hypot(d[0], d[1]) < 1e-12:
            continue
        seg = _route_segment(footprint, checker, cur, th, b, goal, phi_min,
                             last=i == len(xy) - 2)
        poses += list(seg[1:])
        th, cur = float(seg[-1, 2]), seg[-1, :2]
    poses += list(_arrival(checker, poses[-1], goal, th)[1:])
    out = np.array(poses)
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(out, axis=0)) > 1e-12, axis=1)
    return out[keep]


def _route_segment(footprint: FloatArray, checker: CollisionChecker, cur: FloatArray,
                   th: float, b: FloatArray, goal: FloatArray, phi_min: float, *,
                   last: bool) -> FloatArray:
    """Poses (P, 3) from ``cur`` at heading ``th`` along the route segment to ``b``:
    the first heading and way of turning (see :func:`_segment_options`) whose motion is
    collision-free."""
    d = b - cur
    direction = math.atan2(d[1], d[0])
    normal = np.array([-math.sin(direction), math.cos(direction)])
    # Tangent-aligned first; then the headings putting the narrowest width across
    # the segment; then a scan.
    heads = [direction, direction + math.pi / 2 - phi_min, direction - math.pi / 2 - phi_min]
    heads += list(direction + np.linspace(-math.pi, math.pi, 36, endpoint=False))
    for c in heads:
        c = th + math.remainder(c - th, 2 * math.pi)
        proj = (footprint @ rotation(c).T) @ normal
        for off in (0.0, -0.5 * float(proj.max() + proj.min())):
            for opt in _segment_options(cur, th, b, c, off, normal, goal, last=last):
                seg = np.array(opt, dtype=float)
                if not segments_hit(checker, seg).any():
                    return seg
    raise NoValidPathCouldBeFound("the triangulation route has a segment the footprint "
                                  "cannot follow at any heading")


def _segment_options(cur: FloatArray, th: float, b: FloatArray, c: float, off: float,
                     normal: FloatArray, goal: FloatArray, *, last: bool
                     ) -> list[list[list[float]]]:
    """The ways to follow the segment ``cur`` -> ``b`` at heading ``c`` (from ``th``),
    shifted ``off`` [m] along the segment's left ``normal`` (0: on the route), in order
    of preference."""
    d = b - cur
    length = float(np.hypot(d[0], d[1]))
    # Side-step diagonally (not straight sideways): a gentler curve to smooth.
    a2 = cur + off * normal + min(3.0 * abs(off), 0.3 * length) * d / length
    b2 = b + off * normal
    if off and last:  # the goal is fixed: rejoin it diagonally too
        b2 = b2 - min(3.0 * abs(off), 0.3 * length) * d / length
    # Prefer turning while moving (a stop to rotate in place leaves the smoothed path a
    # point of near-zero speed and huge curvature): over the whole segment, over its
    # first part, and only then in place.
    early = cur + min(0.5 * length, 0.3) * d / length
    if off:
        return [[[*cur, th], [*a2, c], [*b2, c]],
                [[*cur, th], [*a2, th], [*a2, c], [*b2, c]]]
    options = [[[*cur, th], [*b2, c]], [[*cur, th], [*early, c], [*b2, c]],
               [[*cur, th], [*cur, c], [*b2, c]]]
    if last:  # arrive with the goal heading: no turn in place at the goal
        g_th = c + math.remainder(float(goal[2]) - c, 2 * math.pi)
        options = [[[*cur, th], [*b2, g_th]], [[*cur, th], [*early, g_th], [*b2, g_th]],
                   *options]
    return options


def _arrival(checker: CollisionChecker, last: FloatArray, goal: FloatArray,
             th: float) -> FloatArray:
    """Poses from the route's last pose to the goal pose: turning to the goal heading
    while arriving, else turning in place at the goal."""
    end = goal.copy()
    end[2] = th + math.remainder(goal[2] - th, 2 * math.pi)
    back = np.array([last, end])  # turning to the goal heading while arriving
    if segments_hit(checker, back).any():
        back = np.array([last, [end[0], end[1], th], end])
        if segments_hit(checker, back).any():
            raise NoValidPathCouldBeFound("cannot reach the goal pose from the triangulation "
                                          "route")
    return back


@runtime_checkable
class Planner(Protocol):
    """Anything that plans a collision-free path between two poses on a fixed map for a
    fixed robot (:class:`FootprintPlanner` is the built-in one; plug in your own)."""

    def plan(self, start: Pose | ArrayLike, goal: Pose | ArrayLike) -> PlannedPath:
        """A verified path from ``start`` to ``goal`` (poses ``[x, y, theta]`` in {W})."""
        ...


def pose_array(p: Pose | ArrayLike, name: str) -> FloatArray:
    """``[x, y, theta]`` of a :class:`~triswerve.types.Pose` or 3 numbers (ConfigError
    naming ``name`` otherwise)."""
    if isinstance(p, Pose):
        return p.as_array()
    try:
        a = np.asarray(p, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected a Pose or [x, y, theta], got {p!r}") from None
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name}: expected finite numbers, got {a.tolist()}")
    return a


class FootprintPlanner:
    """The built-in footprint-aware planner, configured once for a map and a robot.

    The collision checker, the SE(2) lattice (rasterised configuration space) and the
    free-space triangulation are built on first use and reused by every :meth:`plan`.

    Parameters
    ----------
    world_map : Map
        The map (:func:`triswerve.planning.maps.load_map`).
    robot : RobotParams or array (M, 2)
        The robot, or its footprint (convex polygon in {B}, counter-clockwise).
    method : {"se2", "triangulation"}
        Lattice A* in SE(2), or the free-space triangulation route.
    lattice : LatticeConfig, optional
        Lattice settings (``"se2"``; also the fallback of ``"triangulation"``).
    smoothing : SmoothingConfig, optional
        Shortcut and spline settings.
    heading : {"planner", "tangent"}, optional
        ``"planner"``: the search's headings, smoothed; ``"tangent"``: apex along the path
        wherever it fits.  Default: ``"planner"`` for ``"se2"``, ``"tangent"`` for
        ``"triangulation"``.
    fallback : bool
        ``"triangulation"``: when its route cannot be verified for the footprint (or its
        smoothing fails), plan with the lattice instead; the result's ``planner`` then says
        ``"triangulation+se2"``.
    """

    def __init__(self, world_map: Map, robot: RobotParams | ArrayLike, *,
                 method: str = "se2", lattice: LatticeConfig | None = None,
                 smoothing: SmoothingConfig | None = None, heading: str | None = None,
                 fallback: bool = True) -> None:
        if method not in PLANNERS:
            raise ConfigError(f"method: expected one of {PLANNERS}, got {method!r}")
        if heading not in (None, "planner", "tangent"):
            raise ConfigError(f"heading: expected 'planner' or 'tangent', got {heading!r}")
        fp = robot.footprint if isinstance(robot, RobotParams) else robot
        self.map = world_map
        self.footprint: FloatArray = np.asarray(fp, dtype=float)
        self.method = method
        self.lattice_config = lattice or LatticeConfig()
        self.smoothing = smoothing or SmoothingConfig()
        self.heading = heading or ("tangent" if method == "triangulation" else "planner")
        self.fallback = fallback
        self.checker = CollisionChecker(world_map, self.footprint)
        self._lattices: dict[LatticeConfig, Lattice] = {}
        self._triangulation: FreeSpaceTriangulation | None = None

    def lattice(self, cfg: LatticeConfig | None = None) -> Lattice:
        """The lattice of ``cfg`` (default: the planner's), built once and cached."""
        cfg = cfg or self.lattice_config
        if cfg not in self._lattices:
            self._lattices[cfg] = build_lattice(self.map, self.footprint, cfg, self.checker)
        return self._lattices[cfg]

    def _triangulated(self) -> FreeSpaceTriangulation:
        if self._triangulation is None:
            self._triangulation = triangulate_free_space(self.map)
        return self._triangulation

    def _lattice_raw(self, s: FloatArray, g: FloatArray, cfg: LatticeConfig) -> FloatArray:
        """The lattice's raw path; where the lattice finds none, the triangulation route's
        narrow passages crossed exactly and the lattice between them
        (:func:`~triswerve.planning.passages.bridge_passages`)."""
        lat = self.lattice(cfg)

        def on_lattice(a: FloatArray, b: FloatArray) -> FloatArray:
            return plan_lattice(self.map, self.footprint, a, b, cfg, self.checker, lat)

        try:
            return on_lattice(s, g)
        except NoValidPathCouldBeFound as e:
            try:
                return bridge_passages(self.footprint, self.checker, self._triangulated(), s, g,
                                       cfg, on_lattice)
            except NoValidPathCouldBeFound as e2:
                raise NoValidPathCouldBeFound(f"{e}; {e2}") from None

    def plan(self, start: Pose | ArrayLike, goal: Pose | ArrayLike) -> PlannedPath:
        """Plan a smoothed collision-free path for the footprint.

        Raises
        ------
        OutsideMap, StartOccupied, GoalOccupied, NoValidPathCouldBeFound, PlannerTimedOut
        """
        t0 = time.perf_counter()
        s, g = pose_array(start, "start"), pose_array(goal, "goal")
        check_endpoints(self.map, self.checker, s, g)
        cfg = self.lattice_config
        name = self.method
        if self.method == "triangulation":
            try:
                raw = _triangulation_raw(self.map, self.footprint, self.checker, s, g,
                                         cfg.margin, self._triangulated())
            except NoValidPathCouldBeFound:
                if not self.fallback:
                    raise
                raw = self._lattice_raw(s, g, cfg)
                name = "triangulation+se2"
        else:
            raw = self._lattice_raw(s, g, cfg)
        # When smoothing fails: the lattice's path (if not tried yet), then the lattice
        # keeping more clearance (more room for the smoother).
        retries = [] if self.method == "triangulation" and not self.fallback else [
            replace(cfg, margin=cfg.margin + 0.03)]
        if name == "triangulation":
            retries.insert(0, cfg)
        while True:
            try:
                sm = smooth_path(raw, self.checker, self.smoothing, heading=self.heading)
                break
            except NoValidPathCouldBeFound:
                if not retries:
                    raise
                raw = self._lattice_raw(s, g, retries.pop(0))
                name = "se2" if self.method == "se2" else "triangulation+se2"
        if not sm.min_clearance >= 0.0:  # the smoother's verification says so; a net
            raise NoValidPathCouldBeFound(
                f"{name}: the smoothed path comes {-1e3 * sm.min_clearance:.2f} mm into an "
                "obstacle (refused, not returned)")
        kabs = np.abs(sm.kappa)
        return PlannedPath(
            poses=sm.poses, s=sm.s, kappa=sm.kappa, length_m=float(sm.s[-1]),
            planning_time_s=time.perf_counter() - t0, min_clearance_m=sm.min_clearance,
            max_curvature_per_m=float(kabs.max()) if len(kabs) else 0.0, planner=name)


def plan(world_map: Map, params: RobotParams, start: Pose | ArrayLike, goal: Pose | ArrayLike,
         *, planner: str = "se2", resolution: float | None = None,
         heading_bins: int | None = None, lattice: LatticeConfig | None = None,
         smoothing: SmoothingConfig | None = None, heading: str | None = None,
         fallback: bool = True) -> PlannedPath:
    """Plan one smoothed collision-free path for the robot's footprint.

    A one-shot :class:`FootprintPlanner` (build one to plan many times on one map: the
    lattice is then built once).

    Parameters
    ----------
    world_map : Map
        The map (see :func:`triswerve.planning.maps.load_map`).
    params : RobotParams
        The robot; its ``footprint`` (convex polygon in {B}) is what must stay free.
    start, goal : Pose or array (3,)
        Poses ``[x, y, theta]`` in {W} [m, m, rad].
    planner : {"se2", "triangulation"}
        Lattice A* in SE(2), or the free-space triangulation route.
    resolution, heading_bins : optional
        Lattice spacing [m] and heading bins per turn (default: ``lattice``'s, else
        :class:`LatticeConfig`'s 0.05 m and 36); a value that contradicts ``lattice``'s
        raises ConfigError.
    lattice, smoothing, heading, fallback
        As in :class:`FootprintPlanner`.

    Raises
    ------
    ConfigError, OutsideMap, StartOccupied, GoalOccupied, NoValidPathCouldBeFound,
    PlannerTimedOut
    """
    if planner not in PLANNERS:
        raise ConfigError(f"planner: expected one of {PLANNERS}, got {planner!r}")
    cfg = lattice or LatticeConfig()
    for field, value in (("resolution", resolution), ("heading_bins", heading_bins)):
        if value is not None and lattice is not None and getattr(lattice, field) != value:
            raise ConfigError(f"{field}={value!r} contradicts lattice.{field}="
                              f"{getattr(lattice, field)!r}; give one of them")
    cfg = replace(cfg, resolution=cfg.resolution if resolution is None else resolution,
                  heading_bins=cfg.heading_bins if heading_bins is None else heading_bins)
    return FootprintPlanner(world_map, params, method=planner, lattice=cfg, smoothing=smoothing,
                            heading=heading, fallback=fallback).plan(start, goal)
