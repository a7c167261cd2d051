"""Free-space triangulation route finder (the paper's Sec. 3): Delaunay + A* + funnel.

The free space is triangulated from samples of the walls and obstacle boundaries
(``scipy.spatial.Delaunay``, Qhull; the Delaunay triangulation is unique for points in
general position, so it is the one the paper's Bowyer-Watson would build).  Ellipses are
replaced by circumscribed polygons (conservative: the chords never cut into the ellipse).
On occupancy grids the corners of the boundary cells are samples too (so the triangles
follow the cells exactly).  Triangles that overlap an obstacle or an occupied cell are
dropped.  A* runs over the remaining triangles
(nodes are the midpoints of crossed edges); an edge is crossed only when it is longer
than the footprint's **smallest width** (its minimum over headings) plus twice the
margin -- a necessary condition for the robot to pass, not a sufficient one: the route
is a guide, and every path built from it is verified with the real footprint.  The
string-pulled route (simple stupid funnel algorithm) uses portals shrunk at both ends by
the footprint's circumradius plus the margin plus 5 cm (at most to the edge's midpoint),
so it keeps off obstacle corners.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

from triswerve.bounds import MAX_BOUNDARY_POINTS, check_size
from triswerve.errors import MapError, NoValidPathCouldBeFound
from triswerve.planning.collision import convex_polygons_overlap, min_width
from triswerve.planning.maps import EllipseObstacle, Map
from triswerve.types import FloatArray


@dataclass(frozen=True)
class FreeSpaceTriangulation:
    """Triangles covering (a conservative part of) the free space of a map."""

    points: FloatArray
    """Triangle vertices [m] in {W}, shape (P, 2)."""
    triangles: np.ndarray
    """Vertex indices of the free triangles, counter-clockwise, shape (T, 3)."""
    neighbors: np.ndarray
    """Index of the free triangle across the edge opposite each vertex, -1 if none, (T, 3)."""


@dataclass(frozen=True)
class TriangleRoute:
    """A route through the triangulation and its string-pulled polyline."""

    triangles: np.ndarray
    """Indices of the triangles crossed, start to goal, shape (n,)."""
    portals: FloatArray
    """Crossed edges as (left, right) end points [m], shape (n - 1, 2, 2)."""
    polyline: FloatArray
    """String-pulled path from start to goal [m] in {W}, shape (k, 2)."""
    min_portal_width: float
    """Shortest crossed edge [m]."""
    required_width: float
    """Edge length required: the footprint's smallest width plus twice the margin [m]."""
    portal_widths: FloatArray
    """Length of each crossed edge before the portals were shrunk [m], shape (n - 1,)."""


def _subdivide(poly: FloatArray, spacing: float) -> FloatArray:
    """Points along a closed polygon's edges at most ``spacing`` apart."""
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=False):
        n = max(1, math.ceil(np.linalg.norm(b - a) / spacing))
        t = np.arange(n)[:, None] / n
        out.append(a + t * (b - a))
    return np.vstack(out)


def obstacle_polygons(world_map: Map, ellipse_sides: int = 24) -> list[FloatArray]:
    """Every obstacle as a CCW convex polygon (ellipses circumscribed, so conservative)."""
    polys = []
    for ob in world_map.obstacles:
        if isinstance(ob, EllipseObstacle):
            polys.append(ob.boundary(ellipse_sides, circumscribed=True))
        else:
            polys.append(ob.vertices)
    return polys


def triangulate_free_space(world_map: Map, spacing: float = 0.15) -> FreeSpaceTriangulation:
    """Delaunay triangulation of the free space from boundary samples ``spacing`` apart."""
    xmin, xmax, ymin, ymax = world_map.bounds
    walls = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    polys = obstacle_polygons(world_map)
    perimeter = sum(float(np.sum(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)))
                    for p in [walls, *polys])
    corners = [] if world_map.grid is None else [world_map.grid.boundary_corners()]
    check_size(perimeter / spacing + len(polys) * 24 + sum(len(c) for c in corners),
               MAX_BOUNDARY_POINTS, f"{world_map.source}: boundary samples {spacing:g} m apart",
               MapError, "is the map in metres?")
    pts = np.vstack([_subdivide(walls, spacing)] + [_subdivide(p, spacing) for p in polys]
                    + corners)
    # Obstacles may touch the walls or each other: merge coincident samples.
    pts = np.unique(np.round(pts, 9), axis=0)
    tri = Delaunay(pts)
    simp = tri.simplices.copy()
    v = pts[simp]
    cross = ((v[:, 1, 0] - v[:, 0, 0]) * (v[:, 2, 1] - v[:, 0, 1])
             - (v[:, 1, 1] - v[:, 0, 1]) * (v[:, 2, 0] - v[:, 0, 0]))
    nbr = tri.neighbors.copy()
    flip = cross < 0
    simp[flip] = simp[flip][:, [0, 2, 1]]
    nbr[flip] = nbr[flip][:, [0, 2, 1]]
    v = pts[simp]
    bad = np.abs(cross) < 1e-12
    tlo, thi = v.min(axis=1), v.max(axis=1)
    for p in polys:
        # Only triangles whose bounding box meets the obstacle's can overlap it.
        lo, hi = p.min(axis=0), p.max(axis=0)
        cand = np.flatnonzero(np.all((thi > lo) & (tlo < hi), axis=1) & ~bad)
        if len(cand):
            bad[cand] |= convex_polygons_overlap(v[cand], p, tol=1e-9)
    if world_map.grid is not None:  # triangles overlapping occupied cells (exact)
        bad[~bad] = world_map.grid.signed_distance(v[~bad]) < -1e-9
    keep = ~bad
    new_index = -np.ones(len(simp), dtype=int)
    new_index[keep] = np.arange(int(keep.sum()))
    nb = nbr[keep]
    nb = np.where(nb >= 0, new_index[np.maximum(nb, 0)], -1)
    return FreeSpaceTriangulation(pts, simp[keep], nb)


def _locate(ft: FreeSpaceTriangulation, p: FloatArray) -> int:
    """Index of a free triangle containing point p, or -1."""
    v = ft.points[ft.triangles]
    a, b, c = v[:, 0], v[:, 1], v[:, 2]

    def side(u: FloatArray, w: FloatArray) -> FloatArray:
        return (w[:, 0] - u[:, 0]) * (p[1] - u[:, 1]) - (w[:, 1] - u[:, 1]) * (p[0] - u[:, 0])

    inside = (side(a, b) >= -1e-12) & (side(b, c) >= -1e-12) & (side(c, a) >= -1e-12)
    idx = np.flatnonzero(inside)
    return int(idx[0]) if len(idx) else -1


def _funnel(start: FloatArray, goal: FloatArray, portals: list[tuple[FloatArray, FloatArray]]
            ) -> FloatArray:
    """Simple stupid funnel algorithm (Mononen) over (left, right) portals."""
    # On plain float pairs: the loop is scalar, and numpy scalars would cost ~10x more.
    Pt = tuple[float, float]

    def area2(a: Pt, b: Pt, c: Pt) -> float:
        return (c[0] - a[0]) * (b[1] - a[1]) - (b[0] - a[0]) * (c[1] - a[1])

    def close(a: Pt, b: Pt) -> bool:  # np.allclose(a, b) with its default tolerances
        return (abs(a[0] - b[0]) <= 1e-8 + 1e-5 * abs(b[0])
                and abs(a[1] - b[1]) <= 1e-8 + 1e-5 * abs(b[1]))

    def pt(p: FloatArray) -> Pt:
        return (float(p[0]), float(p[1]))

    s0, g0 = pt(start), pt(goal)
    pts = [(s0, s0), *((pt(a), pt(b)) for a, b in portals), (g0, g0)]
    path: list[Pt] = [s0]
    apex, left, right = s0, s0, s0
    ai = li = ri = 0
    i = 1
    while i < len(pts):
        pl, pr = pts[i]
        if area2(apex, right, pr) <= 0.0:
            if close(apex, right) or area2(apex, left, pr) > 0.0:
                right, ri = pr, i
            else:
                path.append(left)
                apex, ai = left, li
                left, right, li, ri = apex, apex, ai, ai
                i = ai + 1
                continue
        if area2(apex, left, pl) >= 0.0:
            if close(apex, left) or area2(apex, right, pl) < 0.0:
                left, li = pl, i
            else:
                path.append(right)
                apex, ai = right, ri
                left, right, li, ri = apex, apex, ai, ai
                i = ai + 1
                continue
        i += 1
    path.append(g0)
    out = np.array(path, dtype=float)
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9
    return out[keep]


def find_route(ft: FreeSpaceTriangulation, start: FloatArray, goal: FloatArray,
               footprint: FloatArray, margin: float = 0.01,
               corner_clearance: float = 0.05) -> TriangleRoute:
    """A* over the free triangles from ``start`` to ``goal`` (x, y) with the passage-width
    check, then string pulling.  The string-pulled path keeps the footprint's
    circumradius + ``margin`` + ``corner_clearance`` [m] from obstacle corners where the
    crossed edges are long enough.

    Raises
    ------
    NoValidPathCouldBeFound
        Start or goal is not in a free triangle, or no sequence of edges at least
        ``required_width`` long connects them.
    """
    wmin, _ = min_width(footprint)
    need = wmin + 2.0 * margin
    s_t, g_t = _locate(ft, start), _locate(ft, goal)
    if s_t < 0 or g_t < 0:
        which = "start" if s_t < 0 else "goal"
        raise NoValidPathCouldBeFound(f"the {which} is not inside the triangulated free space")
    pts, tris, nbr = ft.points, ft.triangles, ft.neighbors
    g = {s_t: 0.0}
    pos = {s_t: np.asarray(start, float)}
    parent: dict[int, tuple[int, int]] = {}
    heap = [(float(np.linalg.norm(goal - start)), 0.0, s_t)]
    closed: set[int] = set()
    found = False
    while heap:
        _, gs, t = heapq.heappop(heap)
        if t in closed:
            continue
        if t == g_t:
            found = True
            break
        closed.add(t)
        for j in range(3):
            n = int(nbr[t, j])
            if n < 0 or n in closed:
                continue
            a, b = pts[tris[t, (j + 1) % 3]], pts[tris[t, (j + 2) % 3]]
            if np.linalg.norm(b - a) < need:
                continue  # narrower than the footprint's smallest width: cannot pass
            mid = 0.5 * (a + b)
            ng = gs + float(np.linalg.norm(mid - pos[t]))
            if ng < g.get(n, math.inf):
                g[n], pos[n], parent[n] = ng, mid, (t, j)
                heapq.heappush(heap, (ng + float(np.linalg.norm(goal - mid)), ng, n))
    if not found:
        raise NoValidPathCouldBeFound(
            f"no route through the free-space triangulation whose edges are all wider than "
            f"the footprint's smallest width ({wmin:.4f} m) plus 2 x {margin:g} m margin")
    chain = [g_t]
    edges = []
    while chain[-1] != s_t:
        t, j = parent[chain[-1]]
        edges.append((t, j))
        chain.append(t)
    chain.reverse()
    edges.reverse()
    portals = []
    widths = []
    # Keep the circumradius plus margin and ``corner_clearance`` off obstacle corners where
    # the edge allows (any heading fits there, and the smoother has room to round the
    # turn), else pass through the edge's middle.
    r = float(np.max(np.linalg.norm(footprint, axis=1))) + margin + corner_clearance
    for t, j in edges:
        # Triangle t is CCW; walking out across edge (v[j+1], v[j+2]), v[j+2] is on the left.
        right, left = pts[tris[t, (j + 1) % 3]], pts[tris[t, (j + 2) % 3]]
        length = float(np.linalg.norm(left - right))
        widths.append(length)
        u = (left - right) / length
        shrink = min(r, 0.5 * length)
        portals.append((left - shrink * u, right + shrink * u))
    poly = _funnel(np.asarray(start, float), np.asarray(goal, float), portals)
    portal_arr = np.array([[p[0], p[1]] for p in portals]).reshape(-1, 2, 2)
    return TriangleRoute(np.array(chain), portal_arr, poly,
                         min(widths) if widths else math.inf, need, np.array(widths))
