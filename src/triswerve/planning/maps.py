"""Planning maps: a rectangular walled area with compact convex obstacles.

Obstacles are convex polygons (given by vertices in either winding, or in H-form
``{p | A p <= b}``) and ellipses (circles are ellipses with equal radii).  Maps load from
TOML or JSON files with the structure documented in ``docs/maps.md``; every problem is
reported as a :class:`~triswerve.errors.MapError` naming the file, the obstacle's index
and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linprog

from triswerve import validation
from triswerve.bounds import MAX_MAP_EXTENT
from triswerve.errors import MapError
from triswerve.io import read_named_document
from triswerve.types import FloatArray
from triswerve.validation import number, number_array

if TYPE_CHECKING:
    from triswerve.planning.grid import OccupancyGrid

BUILTIN_MAPS = ("paper", "doorway")
_EPS = 1e-9


@dataclass(frozen=True)
class PolygonObstacle:
    """A convex polygonal obstacle in {W}."""

    vertices: FloatArray
    """Vertices [m] in {W}, counter-clockwise, shape (V, 2)."""
    kind: str = "polygon"
    """How the file gave it: ``"polygon"`` or ``"halfspaces"``."""

    @property
    def normals(self) -> FloatArray:
        """Outward unit edge normals, shape (V, 2); edge i runs from vertex i to i+1."""
        d = np.roll(self.vertices, -1, axis=0) - self.vertices
        n = np.stack([d[:, 1], -d[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @property
    def offsets(self) -> FloatArray:
        """``b`` of the H-form ``normals @ p <= b`` [m], shape (V,)."""
        return np.einsum("ij,ij->i", self.normals, self.vertices)

    def bbox(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m]."""
        v = self.vertices
        return (float(v[:, 0].min()), float(v[:, 0].max()),
                float(v[:, 1].min()), float(v[:, 1].max()))


@dataclass(frozen=True)
class EllipseObstacle:
    """An elliptical (or circular) obstacle in {W}."""

    center: FloatArray
    """Centre [m] in {W}, shape (2,)."""
    radii: FloatArray
    """Semi-axes ``(a, b)`` [m] along the ellipse's own x and y axes, shape (2,)."""
    angle: float = 0.0
    """Rotation of the ellipse's x axis from world x [rad]."""
    kind: str = "ellipse"
    """How the file gave it: ``"ellipse"`` or ``"circle"``."""

    @property
    def rotation(self) -> FloatArray:
        """Rotation matrix of the ellipse axes in {W}, shape (2, 2)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    @property
    def shape_matrix(self) -> FloatArray:
        """``E`` with the ellipse ``{p | (p-c)^T E^-1 (p-c) <= 1}`` [m^2], shape (2, 2)."""
        r = self.rotation
        return r @ np.diag(self.radii**2) @ r.T

    def bbox(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] (tight: support function along the axes)."""
        e = self.shape_matrix
        hx, hy = math.sqrt(e[0, 0]), math.sqrt(e[1, 1])
        cx, cy = float(self.center[0]), float(self.center[1])
        return cx - hx, cx + hx, cy - hy, cy + hy

    def boundary(self, n: int = 64, circumscribed: bool = False) -> FloatArray:
        """``n`` boundary points [m], CCW, shape (n, 2).

        With ``circumscribed`` the points are the vertices of a polygon that contains the
        ellipse (a regular polygon circumscribing the unit circle, mapped affinely).
        """
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        scale = 1.0 / math.cos(math.pi / n) if circumscribed else 1.0
        unit = scale * np.stack([np.cos(t), np.sin(t)], axis=1)
        return self.center + (unit * self.radii) @ self.rotation.T


Obstacle = PolygonObstacle | EllipseObstacle


@dataclass(frozen=True)
class Map:
    """A walled rectangular area with convex obstacles; the free space is what is left."""

    name: str
    """Map name (the file stem unless the file names it)."""
    bounds: tuple[float, float, float, float]
    """Walls ``(xmin, xmax, ymin, ymax)`` [m] in {W}; the robot must stay inside."""
    obstacles: tuple[Obstacle, ...]
    """Compact convex obstacles in {W}."""
    start: tuple[float, float, float] | None = None
    """Suggested start pose ``(x [m], y [m], theta [rad])``, if the file gives one."""
    goal: tuple[float, float, float] | None = None
    """Suggested goal pose ``(x [m], y [m], theta [rad])``, if the file gives one."""
    source: str = "<map>"
    """Where the map came from (file path or ``map 'name'``), used in messages."""
    grid: OccupancyGrid | None = None
    """Occupied cells of an occupancy grid (:mod:`triswerve.planning.grid`), if any: they
    are obstacles too (outside the grid's extent only the bounds and obstacles apply)."""

    @property
    def polygons(self) -> tuple[PolygonObstacle, ...]:
        """The polygonal obstacles (vertex and H-form)."""
        return tuple(o for o in self.obstacles if isinstance(o, PolygonObstacle))

    @property
    def ellipses(self) -> tuple[EllipseObstacle, ...]:
        """The elliptical and circular obstacles."""
        return tuple(o for o in self.obstacles if isinstance(o, EllipseObstacle))

    def contains_point(self, xy: FloatArray) -> np.ndarray:
        """Whether points (K, 2) lie inside the walls (boolean (K,))."""
        xmin, xmax, ymin, ymax = self.bounds
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        return (p[:, 0] >= xmin) & (p[:, 0] <= xmax) & (p[:, 1] >= ymin) & (p[:, 1] <= ymax)


# --- parsing ---------------------------------------------------------------------------


def _number(v: Any, where: str, positive: bool = False) -> float:
    return number(v, where, error=MapError, minimum=0.0 if positive else -math.inf,
                  strict=positive)


def _array(v: Any, where: str, shape: tuple[int | None, ...]) -> FloatArray:
    return number_array(v, where, shape, error=MapError)


def convex_polygon_ccw(poly: FloatArray, where: str) -> FloatArray:
    """Validate a convex simple polygon and return it counter-clockwise
    (:func:`triswerve.validation.convex_polygon_ccw` raising MapError)."""
    return validation.convex_polygon_ccw(poly, where, error=MapError)


def halfspaces_to_polygon(a: FloatArray, b: FloatArray, where: str) -> FloatArray:
    """Vertices (CCW) of the bounded polygon ``{p | A p <= b}``.

    Raises
    ------
    MapError
        The set is empty, unbounded or has zero area.
    """
    norms = np.linalg.norm(a, axis=1)
    if np.any(norms < 1e-12):
        raise MapError(f"{where}.A: row {int(np.argmin(norms))} is zero")
    for direction in ([1, 0], [-1, 0], [0, 1], [0, -1]):
        res = linprog(-np.asarray(direction, float), A_ub=a, b_ub=b, bounds=[(None, None)] * 2,
                      method="highs")
        if res.status == 2:
            raise MapError(f"{where}: empty set (A p <= b has no solution)")
        if res.status == 3:
            raise MapError(f"{where}: unbounded set; expected a bounded polygon (add rows to A, b)")
    # Vertex enumeration: feasible pairwise intersections of the boundary lines.
    pts = []
    m = a.shape[0]
    for i in range(m):
        for j in range(i + 1, m):
            mat = a[[i, j]]
            if abs(np.linalg.det(mat)) < 1e-12:
                continue
            p = np.linalg.solve(mat, b[[i, j]])
            if np.all(a @ p <= b + 1e-9 * (1 + np.abs(b))):
                pts.append(p)
    if len(pts) < 3:
        raise MapError(f"{where}: degenerate set (zero area)")
    pts_a = np.array(pts)
    c = pts_a.mean(axis=0)
    order = np.argsort(np.arctan2(pts_a[:, 1] - c[1], pts_a[:, 0] - c[0]))
    pts_a = pts_a[order]
    keep = np.linalg.norm(pts_a - np.roll(pts_a, 1, axis=0), axis=1) > 1e-9
    pts_a = pts_a[keep] if keep.sum() >= 3 else pts_a
    return convex_polygon_ccw(pts_a, where)


def _obstacle(o: Any, where: str) -> Obstacle:
    if not isinstance(o, dict):
        raise MapError(f"{where}: expected a table with a 'type' field, got {o!r}")
    kind = o.get("type")
    if not isinstance(kind, str):
        raise MapError(f"{where}.type: expected a string, got {kind!r}")
    fields = {
        "polygon": {"type", "vertices"},
        "halfspaces": {"type", "A", "b"},
        "circle": {"type", "center", "radius"},
        "ellipse": {"type", "center", "radii", "angle"},
    }
    if kind not in fields:
        raise MapError(f"{where}.type: expected one of {sorted(fields)}, got {kind!r}")
    unknown = sorted(set(o) - fields[kind])
    if unknown:
        raise MapError(f"{where}.{unknown[0]}: unknown field for a {kind}; "
                       f"expected {sorted(fields[kind])}")
    for f in sorted(fields[kind] - {"angle"}):
        if f not in o:
            raise MapError(f"{where}.{f}: missing required field")
    if kind == "polygon":
        v = _array(o["vertices"], f"{where}.vertices", (None, 2))
        return PolygonObstacle(convex_polygon_ccw(v, f"{where}.vertices"), "polygon")
    if kind == "halfspaces":
        a = _array(o["A"], f"{where}.A", (None, 2))
        b = _array(o["b"], f"{where}.b", (a.shape[0],))
        return PolygonObstacle(halfspaces_to_polygon(a, b, where), "halfspaces")
    center = _array(o["center"], f"{where}.center", (2,))
    if kind == "circle":
        r = _number(o["radius"], f"{where}.radius", positive=True)
        return EllipseObstacle(center, np.array([r, r]), 0.0, "circle")
    radii = _array(o["radii"], f"{where}.radii", (2,))
    if np.any(radii <= 0):
        raise MapError(f"{where}.radii: expected two positive semi-axes [m], got {radii.tolist()}")
    angle = _number(o.get("angle", 0.0), f"{where}.angle")
    return EllipseObstacle(center, radii, angle, "ellipse")


def _pose(v: Any, where: str) -> tuple[float, float, float]:
    a = _array(v, where, (3,))
    return float(a[0]), float(a[1]), float(a[2])


def map_from_dict(data: object, source: str = "<dict>") -> Map:
    """Build and validate a map from the TOML/JSON structure of ``docs/maps.md``."""
    try:
        if not isinstance(data, dict):
            raise MapError(f"expected a table at top level, got {type(data).__name__}")
        allowed = {"name", "bounds", "obstacles", "start", "goal"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise MapError(f"{unknown[0]}: unknown field; expected one of {sorted(allowed)}")
        if "bounds" not in data or not isinstance(data["bounds"], dict):
            raise MapError("bounds: missing table with xmin, xmax, ymin, ymax")
        bd = data["bounds"]
        for k in sorted(set(bd) - {"xmin", "xmax", "ymin", "ymax"}):
            raise MapError(f"bounds.{k}: unknown field; expected xmin, xmax, ymin, ymax")
        vals = []
        for k in ("xmin", "xmax", "ymin", "ymax"):
            if k not in bd:
                raise MapError(f"bounds.{k}: missing required field [m]")
            vals.append(_number(bd[k], f"bounds.{k}"))
        xmin, xmax, ymin, ymax = vals
        far = max(vals, key=abs)
        if abs(far) > MAX_MAP_EXTENT:
            raise MapError(f"bounds: {far:g} m is beyond the limit of "
                           f"+-{MAX_MAP_EXTENT:g} m; is the map in metres?")
        if xmax <= xmin or ymax <= ymin:
            raise MapError(f"bounds: expected xmin < xmax and ymin < ymax, got {vals}")
        obs_raw = data.get("obstacles", [])
        if not isinstance(obs_raw, list):
            raise MapError(f"obstacles: expected an array of tables, got {obs_raw!r}")
        obstacles = []
        for i, o in enumerate(obs_raw):
            where = f"obstacles[{i}]"
            ob = _obstacle(o, where)
            bx = ob.bbox()
            tol = 1e-9 * max(xmax - xmin, ymax - ymin)
            if (bx[0] < xmin - tol or bx[1] > xmax + tol or bx[2] < ymin - tol
                    or bx[3] > ymax + tol):
                raise MapError(
                    f"{where} ({ob.kind}): extends outside the bounds (its box "
                    f"x [{bx[0]:.4g}, {bx[1]:.4g}], y [{bx[2]:.4g}, {bx[3]:.4g}] vs bounds "
                    f"x [{xmin:.4g}, {xmax:.4g}], y [{ymin:.4g}, {ymax:.4g}]); expected inside"
                )
            obstacles.append(ob)
        start = _pose(data["start"], "start") if "start" in data else None
        goal = _pose(data["goal"], "goal") if "goal" in data else None
        name = data.get("name", Path(source).stem)
        if not isinstance(name, str):
            raise MapError(f"name: expected a string, got {name!r}")
        return Map(name, (xmin, xmax, ymin, ymax), tuple(obstacles), start, goal, source)
    except MapError as e:
        raise MapError(f"{source}: {e}") from None


def load_grid_map(path: str | Path, *, unknown_occupied: bool = True) -> Map:
    """A map of one occupancy grid (``map.yaml``, :mod:`triswerve.planning.grid`): walls
    at the grid's extent, no convex obstacles, no suggested start or goal."""
    from triswerve.planning.grid import load_occupancy_grid

    grid = load_occupancy_grid(path, unknown_occupied=unknown_occupied)
    return Map(Path(path).stem, grid.extent, (), source=str(path), grid=grid)


def load_map(name_or_path: str | Path) -> Map:
    """Load a built-in map by name (``paper``, ``doorway``), a TOML / JSON map file (which
    may name an occupancy grid in ``grid``), or a ROS / Nav2 ``map.yaml``
    (:mod:`triswerve.planning.grid`)."""
    if str(name_or_path).lower().endswith((".yaml", ".yml")):
        return load_grid_map(name_or_path)
    data, source = read_named_document(str(name_or_path), BUILTIN_MAPS, "maps", "map", MapError)
    if isinstance(data, dict) and "grid" in data:
        from triswerve.planning.grid import split_grid_field

        data, grid = split_grid_field(data, source)
        return replace(map_from_dict(data, source=source), grid=grid)
    return map_from_dict(data, source=source)
