"""``plan``: footprint-aware path planning from a start pose to a goal pose.

Two planners share one output: ``"se2"`` (A* on an (x, y, heading) lattice with exact
per-heading footprint checks) and ``"triangulation"`` (the paper's free-space Delaunay
triangulation + A* + funnel, with tangent-aligned headings where they fit).  Both end
in the same smoother, whose output is verified for the real footprint at <= 1 cm /
<= 1 degree spacing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import (
    GoalOccupied,
    NoValidPathCouldBeFound,
    OutsideMap,
    StartOccupied,
)
from triswerve.geometry import rotation
from triswerve.planning.collision import CollisionChecker, min_width
from triswerve.planning.maps import Map
from triswerve.planning.se2_astar import LatticeConfig, densify, plan_lattice
from triswerve.planning.smoothing import SmoothingConfig, smooth_path
from triswerve.planning.triangulation import find_route, triangulate_free_space
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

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
    """Smallest exact footprint-to-obstacle/wall distance over all poses [m]."""
    max_curvature_per_m: float
    """Largest |kappa| [1/m]."""
    planner: str
    """Which planner produced it: ``"se2"`` or ``"triangulation"`` (``"triangulation+se2"``
    when the triangulation route could not be verified and the lattice took over)."""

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
            what = "the walls" if i == len(d) - 1 else (
                f"obstacle {i} ({world_map.obstacles[i].kind})")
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
                       start: FloatArray, goal: FloatArray, margin: float) -> FloatArray:
    """Pose path from the triangulation route: tangent headings where the footprint fits,
    else a width-feasible heading; every segment and turn checked exactly.

    A width-feasible heading puts the footprint's narrowest width across the segment; as
    the footprint's extent across the segment need not be centred on its origin, such a
    segment may also be shifted sideways so that the extent is centred on the route.
    """
    ft = triangulate_free_space(world_map)
    route = find_route(ft, start[:2], goal[:2], footprint, margin)
    xy = _merge_collinear(route.polyline)
    _, phi_min = min_width(footprint)
    poses = [start.copy()]
    th = float(start[2])
    cur = np.asarray(start[:2], dtype=float)
    for i, b in enumerate(xy[1:]):
        last = i == len(xy) - 2
        d = b - cur
        if np.hypot(d[0], d[1]) < 1e-12:
            continue
        direction = math.atan2(d[1], d[0])
        normal = np.array([-math.sin(direction), math.cos(direction)])
        # Tangent-aligned first; then the headings putting the narrowest width across
        # the segment; then a scan.
        heads = [direction, direction + math.pi / 2 - phi_min, direction - math.pi / 2 - phi_min]
        heads += list(direction + np.linspace(-math.pi, math.pi, 36, endpoint=False))
        chosen = None
        for c in heads:
            c = th + math.remainder(c - th, 2 * math.pi)
            proj = (footprint @ rotation(c).T) @ normal
            length = float(np.hypot(d[0], d[1]))
            for off in (0.0, -0.5 * float(proj.max() + proj.min())):
                # Side-step diagonally (not straight sideways): a gentler curve to smooth.
                a2 = cur + off * normal + min(3.0 * abs(off), 0.3 * length) * d / length
                b2 = b + off * normal
                if off and last:  # the goal is fixed: rejoin it diagonally too
                    b2 = b2 - min(3.0 * abs(off), 0.3 * length) * d / length
                # Prefer turning while moving (a stop to rotate in place leaves the
                # smoothed path a point of near-zero speed and huge curvature): over the
                # whole segment, over its first part, and only then in place.
                early = cur + min(0.5 * length, 0.3) * d / length
                if off:
                    options = [[[*cur, th], [*a2, c], [*b2, c]],
                               [[*cur, th], [*a2, th], [*a2, c], [*b2, c]]]
                else:
                    options = [[[*cur, th], [*b2, c]], [[*cur, th], [*early, c], [*b2, c]],
                               [[*cur, th], [*cur, c], [*b2, c]]]
                    if last:  # arrive with the goal heading: no turn in place at the goal
                        g_th = c + math.remainder(float(goal[2]) - c, 2 * math.pi)
                        options = [[[*cur, th], [*b2, g_th]], [[*cur, th], [*early, g_th],
                                                               [*b2, g_th]], *options]
                for opt in options:
                    seg = np.array(opt, dtype=float)
                    if not checker.collides(densify(seg)).any():
                        chosen = (c, seg)
                        break
                if chosen is not None:
                    break
            if chosen is not None:
                break
        if chosen is None:
            raise NoValidPathCouldBeFound("the triangulation route has a segment the footprint "
                                          "cannot follow at any heading")
        c, seg = chosen
        poses += list(seg[1:])
        th, cur = float(seg[-1, 2]), seg[-1, :2]
    end = goal.copy()
    end[2] = th + math.remainder(goal[2] - th, 2 * math.pi)
    back = np.array([poses[-1], end])  # turning to the goal heading while arriving
    if checker.collides(densify(back)).any():
        back = np.array([poses[-1], [end[0], end[1], th], end])
        if checker.collides(densify(back)).any():
            raise NoValidPathCouldBeFound("cannot reach the goal pose from the triangulation "
                                          "route")
    poses += list(back[1:])
    out = np.array(poses)
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(out, axis=0)) > 1e-12, axis=1)
    return out[keep]


def plan(world_map: Map, params: RobotParams, start: ArrayLike, goal: ArrayLike, *,
         planner: str = "se2", resolution: float = 0.05, heading_bins: int = 36,
         lattice: LatticeConfig | None = None, smoothing: SmoothingConfig | None = None,
         heading: str | None = None, fallback: bool = True) -> PlannedPath:
    """Plan a smoothed collision-free path for the robot's footprint.

    Parameters
    ----------
    world_map : Map
        The map (see :func:`triswerve.planning.maps.load_map`).
    params : RobotParams
        The robot; its ``footprint`` (convex polygon in {B}) is what must stay free.
    start, goal : array (3,)
        Poses ``[x, y, theta]`` in {W} [m, m, rad].
    planner : {"se2", "triangulation"}
        Lattice A* in SE(2), or the free-space triangulation route.
    resolution, heading_bins
        Lattice spacing [m] and heading bins per turn (``"se2"``; also the fallback).
    lattice, smoothing
        Full settings; ``resolution`` / ``heading_bins`` override ``lattice``'s.
    heading : {"planner", "tangent"}, optional
        ``"planner"``: the search's headings, smoothed; ``"tangent"``: apex along the path
        wherever it fits (the planner's heading elsewhere).  Default: ``"planner"`` for
        ``"se2"``, ``"tangent"`` for ``"triangulation"``.
    fallback : bool
        ``"triangulation"``: when its route cannot be verified for the footprint, plan with
        the lattice instead (the result's ``planner`` then says ``"triangulation+se2"``).

    Raises
    ------
    OutsideMap, StartOccupied, GoalOccupied, NoValidPathCouldBeFound, PlannerTimedOut
    """
    t0 = time.perf_counter()
    if planner not in PLANNERS:
        raise ValueError(f"planner: expected one of {PLANNERS}, got {planner!r}")
    s = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(goal, dtype=float).reshape(3)
    fp = params.footprint
    checker = CollisionChecker(world_map, fp)
    check_endpoints(world_map, checker, s, g)
    cfg = replace(lattice or LatticeConfig(), resolution=resolution, heading_bins=heading_bins)
    scfg = smoothing or SmoothingConfig()
    name = planner
    if planner == "triangulation":
        try:
            raw = _triangulation_raw(world_map, fp, checker, s, g, cfg.margin)
        except NoValidPathCouldBeFound:
            if not fallback:
                raise
            raw = plan_lattice(world_map, fp, s, g, cfg, checker)
            name = "triangulation+se2"
    else:
        raw = plan_lattice(world_map, fp, s, g, cfg, checker)
    mode = heading or ("tangent" if planner == "triangulation" else "planner")
    try:
        sm = smooth_path(raw, checker, scfg, heading=mode)
    except NoValidPathCouldBeFound:
        # Fall back: re-plan keeping more clearance, which leaves the smoother more room.
        cfg2 = replace(cfg, margin=cfg.margin + 0.03)
        raw = plan_lattice(world_map, fp, s, g, cfg2, checker)
        sm = smooth_path(raw, checker, scfg, heading=mode)
    kabs = np.abs(sm.kappa)
    return PlannedPath(
        poses=sm.poses, s=sm.s, kappa=sm.kappa, length_m=float(sm.s[-1]),
        planning_time_s=time.perf_counter() - t0, min_clearance_m=float(sm.clearance.min()),
        max_curvature_per_m=float(kabs.max()) if len(kabs) else 0.0, planner=name)
