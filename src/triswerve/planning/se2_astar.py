"""A* over an (x, y, heading) lattice with exact footprint checks per heading bin.

The configuration space is rasterised once per heading bin: for heading ``theta_k`` a
lattice node ``(x_i, y_j)`` is free when the footprint rotated by ``theta_k`` and placed
there keeps at least ``margin`` from every obstacle and wall.  Polygon obstacles are
handled through their Minkowski sum with the reflected rotated footprint (the exact
C-space obstacle, a convex polygon: the node's distance to it *is* the footprint's
distance to the obstacle); ellipses by the exact distance of the placed footprint.
Moves are holonomic: 8 translations (strafing included) at fixed heading and rotation
in place by one bin.  Cost = length [m] + ``w_rot`` * rotation [rad] + a clearance
penalty.  The heuristic is the 2-D shortest distance on the nodes free for *some*
heading (admissible: it ignores rotation cost and penalty).  The path found is checked
exactly between nodes; a move that fails is banned and the search repeated.
"""

from __future__ import annotations

import heapq
import math
import time
from array import array
from dataclasses import dataclass, field
from typing import Literal, overload

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from triswerve.bounds import MAX_LATTICE_CELLS, check_size
from triswerve.errors import ConfigError, MapError, NoValidPathCouldBeFound, PlannerTimedOut
from triswerve.geometry import rotation
from triswerve.planning.collision import CollisionChecker, footprint_at, point_segment_distance
from triswerve.planning.grid import OccupancyGrid, footprint_blocked
from triswerve.planning.maps import EllipseObstacle, Map
from triswerve.types import BoolArray, FloatArray


@dataclass(frozen=True)
class LatticeConfig:
    """Settings of the SE(2) lattice search."""

    resolution: float = 0.05
    """Grid spacing in x and y [m]."""
    heading_bins: int = 36
    """Number of heading bins over a full turn (36 = 10 degrees)."""
    margin: float = 0.01
    """Clearance every lattice node must keep [m]."""
    w_rot: float = 0.15
    """Cost of rotation [m/rad] (rotating a full turn costs as much as ~0.94 m)."""
    w_clear: float = 1.0
    """Weight of the clearance penalty: a move costs ``length * (1 + w_clear * (1 -
    d / clear_ref))`` when its end node is closer than ``clear_ref`` to an obstacle."""
    clear_ref: float = 0.20
    """Clearance below which moves are penalised [m]."""
    heuristic_weight: float = 1.1
    """A* heuristic inflation: the path costs at most this factor more than the lattice
    optimum.  1.1 cut expansions on ``paper`` from 114 000 (1.0) to 2 000 with the same
    path length (smoothing removes the difference anyway)."""
    max_expansions: int = 5_000_000
    """Expansion budget before PlannerTimedOut."""
    max_time_s: float = 30.0
    """Wall-clock budget of one search [s] before PlannerTimedOut."""

    def __post_init__(self) -> None:
        for f in ("resolution", "w_rot", "clear_ref", "max_time_s"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"LatticeConfig.{f}: expected a positive number, got {v!r}")
        for f in ("margin", "w_clear"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"LatticeConfig.{f}: expected a number >= 0, got {v!r}")
        for f in ("heading_bins", "max_expansions"):
            v = getattr(self, f)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise ConfigError(f"LatticeConfig.{f}: expected a positive integer, got {v!r}")
        if not (math.isfinite(self.heuristic_weight) and self.heuristic_weight >= 1.0):
            raise ConfigError("LatticeConfig.heuristic_weight: expected a number >= 1, got "
                              f"{self.heuristic_weight!r}")


@dataclass(frozen=True)
class Lattice:
    """The rasterised configuration space of one (map, footprint, config)."""

    xs: FloatArray
    """Node x coordinates [m] in {W}, shape (nx,)."""
    ys: FloatArray
    """Node y coordinates [m] in {W}, shape (ny,)."""
    headings: FloatArray
    """Bin headings [rad], shape (K,)."""
    free: np.ndarray
    """Node free with clearance >= margin, boolean (K, ny, nx)."""
    dist: FloatArray
    """Distance [m] from each free node to the nearest blocked node of its heading slice
    (a grid estimate of clearance, for the penalty), shape (K, ny, nx)."""
    cache: dict[tuple[float, float], _SearchTables] = field(
        default_factory=dict, repr=False, compare=False)
    """What :func:`search` derives from the lattice for a penalty ``(w_clear, clear_ref)``,
    computed on the first search and reused by later ones."""


@dataclass(frozen=True)
class _SearchTables:
    """Per-lattice tables of the search, flat, in containers the pure-Python A* loop
    indexes fast (bytes and ``array('d')``: built by copying memory, where ``tolist`` of
    the ~900 000 nodes of ``paper`` took ~25 ms)."""

    free: bytes
    pen: array
    graph: csr_matrix
    """The heuristic's 2-D graph (reversed moves, penalised by the smallest penalty over
    headings)."""


def _from_lowest(poly: FloatArray) -> FloatArray:
    """The CCW polygon's vertices starting at its lowest (then leftmost) one."""
    i = int(np.lexsort((poly[:, 0], poly[:, 1]))[0])
    return np.roll(poly, -i, axis=0)


def _minkowski_cobstacle(obstacle: FloatArray, fp_rot: FloatArray) -> FloatArray:
    """Vertices (CCW) of obstacle ⊕ (−footprint): robot positions where they overlap.

    Both are convex and CCW (so is −footprint): from the sum of their lowest vertices,
    the sum's edges are both polygons' edges merged by direction (edge directions of a
    CCW convex polygon started at its lowest vertex increase through [0, 2 pi))."""
    a, b = _from_lowest(np.asarray(obstacle, dtype=float)), _from_lowest(-fp_rot)
    edges = np.vstack([np.roll(a, -1, axis=0) - a, np.roll(b, -1, axis=0) - b])
    # The first edge from the lowest vertex does not point down (dy >= 0 exactly), so
    # its angle is the smallest in [0, 2 pi); the angles of the edges after it increase.
    ang = np.mod(np.arctan2(edges[:, 1], edges[:, 0]), 2.0 * math.pi)
    edges = edges[np.argsort(ang, kind="stable")]
    return a[0] + b[0] + np.vstack([np.zeros(2), np.cumsum(edges[:-1], axis=0)])


def build_lattice(world_map: Map, footprint: FloatArray, cfg: LatticeConfig,
                  checker: CollisionChecker | None = None) -> Lattice:
    """Rasterise the configuration space per heading bin (exact at every node)."""
    checker = checker or CollisionChecker(world_map, footprint)
    xmin, xmax, ymin, ymax = world_map.bounds
    res = cfg.resolution
    cells = ((xmax - xmin) / res + 1) * ((ymax - ymin) / res + 1) * cfg.heading_bins
    check_size(cells, MAX_LATTICE_CELLS,
               f"{world_map.source}: lattice cells at resolution {res:g} m and "
               f"{cfg.heading_bins} heading bins", MapError, "use a coarser --resolution")
    nx = math.floor((xmax - xmin) / res) + 1
    ny = math.floor((ymax - ymin) / res) + 1
    xs = (xmin + res * np.arange(nx)).astype(np.float64)
    ys = (ymin + res * np.arange(ny)).astype(np.float64)
    headings = 2.0 * math.pi * np.arange(cfg.heading_bins) / cfg.heading_bins
    m = cfg.margin
    free = np.ones((cfg.heading_bins, ny, nx), dtype=bool)
    gx, gy = np.meshgrid(xs, ys)
    ellipse_only = {id(e): EllipseOnly(checker, e) for e in world_map.ellipses
                    if e.radii[0] != e.radii[1]}
    for k, th in enumerate(headings):
        fp = footprint @ rotation(th).T
        sl = free[k]
        # Walls: a convex footprint's extremes are vertices.
        sl &= (gx + fp[:, 0].min() >= xmin + m) & (gx + fp[:, 0].max() <= xmax - m)
        sl &= (gy + fp[:, 1].min() >= ymin + m) & (gy + fp[:, 1].max() <= ymax - m)
        for ob in world_map.polygons:
            _block_polygon(sl, xs, ys, _minkowski_cobstacle(ob.vertices, fp), m)
        for e in world_map.ellipses:
            _block_ellipse(sl, xs, ys, e, fp, float(th), m, checker.radius + m,
                           ellipse_only.get(id(e)))
        if world_map.grid is not None and sl.any():
            _block_grid(sl, world_map.grid, footprint, fp, xs, ys, float(th), m)
        # The outermost ring is never free, so moves never leave the grid.
        sl[0, :] = sl[-1, :] = False
        sl[:, 0] = sl[:, -1] = False
    dist = np.stack([ndimage.distance_transform_edt(f) * res for f in free])
    return Lattice(xs, ys, headings, free, dist)


def _block_polygon(sl: BoolArray, xs: FloatArray, ys: FloatArray, cob: FloatArray,
                   m: float) -> None:
    """Clear the nodes of one heading's slice ``sl`` (ny, nx) whose position lies within
    ``m`` of the C-obstacle ``cob`` (a polygon's Minkowski sum with the footprint)."""
    bx0, bx1 = cob[:, 0].min() - m, cob[:, 0].max() + m
    by0, by1 = cob[:, 1].min() - m, cob[:, 1].max() + m
    i0, i1 = np.searchsorted(xs, [bx0, bx1])
    j0, j1 = np.searchsorted(ys, [by0, by1])
    if i0 >= i1 or j0 >= j1:
        return
    # Separable in x and y: the window's rows and columns broadcast, no meshgrid.
    px, py = xs[i0:i1][None, :], ys[j0:j1][:, None]
    d = np.roll(cob, -1, axis=0) - cob
    nrm = np.stack([d[:, 1], -d[:, 0]], 1) / np.linalg.norm(d, axis=1)[:, None]
    off = np.einsum("ij,ij->i", nrm, cob)
    h = np.full((j1 - j0, i1 - i0), -np.inf)
    for (nx_, ny_), o in zip(nrm, off, strict=True):
        np.maximum(h, px * nx_ + py * ny_ - o, out=h)
    blocked = h < m  # h is a lower bound on the distance outside, <= 0 inside
    jj, ii = np.nonzero(blocked & (h > 0))
    if len(jj):
        q = np.column_stack([px[0, ii], py[jj, 0]])
        dd = point_segment_distance(q[:, None, :], cob[None], np.roll(cob, -1, 0)[None])
        blocked[jj, ii] = dd.min(axis=1) < m
    sl[j0:j1, i0:i1] &= ~blocked


def _block_ellipse(sl: BoolArray, xs: FloatArray, ys: FloatArray, e: EllipseObstacle,
                   fp: FloatArray, th: float, m: float, reach: float,
                   exact: EllipseOnly | None) -> None:
    """Clear the free nodes of one heading's slice ``sl`` where the footprint ``fp``
    (rotated to ``th``) comes within ``m`` of the ellipse ``e``; ``exact`` settles the
    ring of a non-circular ellipse, ``reach`` bounds the nodes that can touch it."""
    bx = e.bbox()
    i0, i1 = np.searchsorted(xs, [bx[0] - reach, bx[1] + reach])
    j0, j1 = np.searchsorted(ys, [bx[2] - reach, bx[3] + reach])
    if i0 >= i1 or j0 >= j1:
        return
    px, py = np.meshgrid(xs[i0:i1], ys[j0:j1])
    cand = sl[j0:j1, i0:i1].copy()
    if not cand.any():
        return
    # In the frame where the ellipse is the unit disc (affine map A), the footprint
    # at p overlaps it iff the mapped centre A(c - p) is within 1 of the mapped
    # footprint A F: one point-to-polygon distance per node, exact.
    amap = np.diag(1.0 / e.radii) @ e.rotation.T
    q = (e.center - np.stack([px[cand], py[cand]], -1)) @ amap.T
    da = _point_polygon_signed_distance(q, fp @ amap.T)
    b = float(e.radii.min())
    if exact is None:
        # A circle: A is a uniform scaling, so b * (da - 1) is the Euclidean gap.
        sub = da < 1.0 + m / b
    else:
        sub = da < 1.0
        # E + disc(m) lies inside E scaled by (1 + m / b) (E holds the disc of its
        # smaller semi-axis b): only that ring needs exact (bisection) distances.
        ring = ~sub & (da < 1.0 + m / b)
        if ring.any():
            poses = np.column_stack([px[cand][ring], py[cand][ring],
                                     np.full(int(ring.sum()), th)])
            sub[ring] = exact.collides(poses, m)
    blk = np.zeros_like(cand)
    blk[cand] = sub
    sl[j0:j1, i0:i1] &= ~blk


def _block_grid(sl: BoolArray, grid: OccupancyGrid, footprint: FloatArray, fp: FloatArray,
                xs: FloatArray, ys: FloatArray, th: float, m: float) -> None:
    """Clear the nodes of one heading's slice ``sl`` whose footprint comes within ``m``
    of an occupied cell of ``grid``."""
    blk = footprint_blocked(grid, fp, xs, ys, m)
    if blk is None:  # nodes not at one offset in the cells: exact node by node
        jj, ii = np.nonzero(sl)
        at = np.column_stack([xs[ii], ys[jj], np.full(len(ii), th)])
        blk = np.zeros_like(sl)
        blk[jj, ii] = grid.signed_distance(footprint_at(footprint, at), cap=m + 1e-9) < m
    sl &= ~blk


def _point_polygon_signed_distance(q: FloatArray, poly: FloatArray) -> FloatArray:
    """Signed distance [m] of points q (N, 2) to a CCW convex polygon (negative inside:
    minus the distance to the boundary)."""
    d = np.roll(poly, -1, axis=0) - poly
    nrm = np.stack([d[:, 1], -d[:, 0]], 1) / np.linalg.norm(d, axis=1)[:, None]
    h = (q @ nrm.T - np.einsum("ij,ij->i", nrm, poly)).max(axis=1)
    out = h.copy()
    outside = h > 0
    if outside.any():
        out[outside] = point_segment_distance(q[outside][:, None, :], poly[None],
                                              np.roll(poly, -1, 0)[None]).min(axis=1)
    return out


class EllipseOnly:
    """Exact distance tests of a footprint against one ellipse (a checker restricted to it;
    the single-ellipse checkers it needs are built once and reused)."""

    def __init__(self, checker: CollisionChecker, e: EllipseObstacle) -> None:
        self.c = checker
        self.i = next(i for i, x in enumerate(checker.ellipses) if x is e)
        self._exact = CollisionChecker(_single_map(checker.map, e), checker.footprint)
        self._scaled: dict[float, CollisionChecker] = {}

    def collides(self, poses: FloatArray, margin: float) -> np.ndarray:
        """Whether each pose (K, 3) is closer than ``margin`` to this ellipse."""
        x = footprint_at(self.c.footprint, poses)
        c = self.c
        if margin <= 0:
            return c._ell_overlap(x)[:, self.i]
        # E + disc(margin) lies inside E scaled by (1 + margin / b) about its centre (E
        # holds the disc of its smaller semi-axis b): only poses overlapping that larger
        # ellipse need the exact (bisection) distance.
        if margin not in self._scaled:
            e = c.ellipses[self.i]
            scaled = type(e)(e.center, e.radii * (1.0 + margin / float(e.radii.min())), e.angle)
            self._scaled[margin] = CollisionChecker(_single_map(c.map, scaled), c.footprint)
        cand = self._scaled[margin]._ell_overlap(x)[:, 0]
        out = c._ell_overlap(x)[:, self.i]
        cand &= ~out  # overlapping poses are blocked already; the ring needs distances
        if cand.any():
            out[cand] = self._exact._ell_dist(x[cand])[:, 0] < margin
        return out


def _single_map(world_map: Map, obstacle: EllipseObstacle) -> Map:
    """A copy of the map holding only ``obstacle`` (for per-obstacle checks)."""
    return Map(world_map.name, world_map.bounds, (obstacle,), source=world_map.source)


def _heuristic_graph(lat: Lattice, minpen: FloatArray) -> csr_matrix:
    """The 2-D graph of the admissible cost-to-go: nodes free for some heading, each move
    into node b costing ``length * (1 + minpen[b])`` where ``minpen`` is the smallest
    clearance penalty of b over headings (a lower bound of every lattice move into b);
    edges reversed, for a Dijkstra from the goal."""
    anyfree = np.asarray(lat.free.any(axis=0), dtype=bool)
    ny, nx = anyfree.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []
    res = float(lat.xs[1] - lat.xs[0]) if len(lat.xs) > 1 else 1.0
    for dj, di in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = anyfree[max(0, -dj):ny - max(0, dj), max(0, -di):nx - max(0, di)]
        b = anyfree[max(0, dj):ny - max(0, -dj) or None, max(0, di):nx - max(0, -di) or None]
        ia = idx[max(0, -dj):ny - max(0, dj), max(0, -di):nx - max(0, di)]
        ib = idx[max(0, dj):ny - max(0, -dj) or None, max(0, di):nx - max(0, -di) or None]
        ok = a & b
        length = res * math.hypot(di, dj)
        mp = minpen.reshape(-1)
        # Dijkstra runs from the goal over reversed edges: the edge b -> a of the reversed
        # graph is the forward move a -> b, which ends in b and pays b's penalty.
        for u_, v_ in ((ia[ok], ib[ok]), (ib[ok], ia[ok])):
            rows.append(v_)
            cols.append(u_)
            w.append(length * (1.0 + mp[v_]))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    ww = np.concatenate(w)
    return coo_matrix((ww, (r, c)), shape=(ny * nx, ny * nx)).tocsr()


def _tables(lat: Lattice, cfg: LatticeConfig) -> _SearchTables:
    """The search tables of ``lat`` for ``cfg``'s penalty (cached on the lattice)."""
    key = (float(cfg.w_clear), float(cfg.clear_ref))
    if key not in lat.cache:
        pen_k = cfg.w_clear * np.clip(1.0 - lat.dist / cfg.clear_ref, 0.0, None)
        minpen = np.where(lat.free, pen_k, np.inf).min(axis=0)
        graph = _heuristic_graph(lat, np.where(np.isfinite(minpen), minpen, 0.0))
        pen = array("d")
        pen.frombytes(np.ascontiguousarray(pen_k, dtype=np.float64).tobytes())
        lat.cache[key] = _SearchTables(np.ascontiguousarray(lat.free, dtype=np.uint8).tobytes(),
                                       pen, graph)
    return lat.cache[key]


def search(lat: Lattice, start: tuple[int, int, int], goal: tuple[int, int, int],
           cfg: LatticeConfig, banned: set[tuple[int, int]] | None = None) -> list[int]:
    """A* from ``start`` to ``goal`` lattice nodes ``(i, j, k)``; returns flat node ids.

    Raises
    ------
    NoValidPathCouldBeFound
        The goal is not reachable on the lattice.
    PlannerTimedOut
        The expansion or time budget ran out.
    """
    nk, ny, nx = lat.free.shape
    res = float(lat.xs[1] - lat.xs[0])
    nxy = nx * ny
    tables = _tables(lat, cfg)
    free, pen = tables.free, tables.pen
    hflat = _position_heuristic(lat, tables, start, goal, cfg.heuristic_weight)
    dtheta = 2.0 * math.pi / nk
    rot_cost = cfg.w_rot * dtheta
    moves = _planar_moves(nx, res)
    s0 = (start[2] * ny + start[1]) * nx + start[0]
    sg = (goal[2] * ny + goal[1]) * nx + goal[0]
    banned = banned or set()
    g: dict[int, float] = {s0: 0.0}
    parent: dict[int, int] = {s0: -1}
    closed: set[int] = set()
    heap = [(hflat[s0 % nxy], 0.0, s0)]
    t0 = time.perf_counter()
    expansions = 0
    push, pop = heapq.heappush, heapq.heappop
    while heap:
        _f, gs, s = pop(heap)
        if s in closed:
            continue
        if s == sg:
            return _backtrack(parent, s)
        closed.add(s)
        expansions += 1
        if expansions > cfg.max_expansions or (
                expansions % 4096 == 0 and time.perf_counter() - t0 > cfg.max_time_s):
            raise PlannerTimedOut(
                f"SE(2) A* stopped after {expansions} expansions and "
                f"{time.perf_counter() - t0:.1f} s without reaching the goal")
        k, xy = divmod(s, nxy)
        base = k * nxy
        for off, length, di, dj in moves:
            n = s + off
            if not free[n]:
                continue
            if di and dj and not (free[s + di] and free[s + dj * nx]):
                continue  # no corner cutting between blocked orthogonal neighbours
            if banned and (s, n) in banned:
                continue
            ng = gs + length * (1.0 + pen[n])
            if ng < g.get(n, math.inf):
                g[n] = ng
                parent[n] = s
                push(heap, (ng + hflat[n - base], ng, n))
        for dk in (1, -1):
            n = ((k + dk) % nk) * nxy + xy
            if not free[n] or (banned and (s, n) in banned):
                continue
            ng = gs + rot_cost
            if ng < g.get(n, math.inf):
                g[n] = ng
                parent[n] = s
                push(heap, (ng + hflat[xy], ng, n))
    raise NoValidPathCouldBeFound(
        "no collision-free path for this footprint on the SE(2) lattice "
        f"(resolution {res:g} m, {nk} heading bins, margin {cfg.margin:g} m)")


def _position_heuristic(lat: Lattice, tables: _SearchTables, start: tuple[int, int, int],
                        goal: tuple[int, int, int], weight: float) -> list[float]:
    """The weighted cost-to-go of every position (any heading) to the goal's, flat (a
    Dijkstra on the heuristic graph); NoValidPathCouldBeFound when the start cannot
    reach it."""
    _nk, ny, nx = lat.free.shape
    h2 = dijkstra(tables.graph, directed=True, indices=goal[1] * nx + goal[0]).reshape(ny, nx)
    if not np.isfinite(h2[start[1], start[0]]):
        raise NoValidPathCouldBeFound(
            "no collision-free path: start and goal are in disconnected regions of the map "
            "for this footprint")
    hflat: list[float] = np.where(np.isfinite(h2), h2 * weight, np.inf).reshape(-1).tolist()
    return hflat


def _planar_moves(nx: int, res: float) -> list[tuple[int, float, int, int]]:
    """The 8 neighbour moves at one heading: (flat offset, length [m], di, dj)."""
    moves = []
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            if di or dj:
                moves.append((dj * nx + di, res * math.hypot(di, dj), di, dj))
    return moves


def _backtrack(parent: dict[int, int], s: int) -> list[int]:
    """The node ids from the start to ``s`` along ``parent``."""
    path = [s]
    while parent[path[-1]] >= 0:
        path.append(parent[path[-1]])
    return path[::-1]


def node_poses(lat: Lattice, nodes: list[int], unwrap: bool = True) -> FloatArray:
    """Poses (N, 3) of flat lattice node ids; headings unwrapped to be continuous."""
    _nk, ny, nx = lat.free.shape
    ids = np.asarray(nodes)
    k, rem = np.divmod(ids, nx * ny)
    j, i = np.divmod(rem, nx)
    th = lat.headings[k]
    if unwrap:
        th = np.unwrap(th)
    return np.column_stack([lat.xs[i], lat.ys[j], th])


EDGE_STEP_M = 0.002
"""Sampling step [m] (and margin) of :func:`segments_hit`'s continuous check."""


def segments_hit(checker: CollisionChecker, poses: FloatArray, margin: float = 0.0
                 ) -> np.ndarray:
    """Per straight SE(2) segment of the pose polyline (M - 1,): whether the footprint
    moving along it comes closer than ``margin`` to an obstacle or wall, anywhere on it.

    Continuous, not only at samples: samples at most EDGE_STEP_M apart in position and
    EDGE_STEP_M / radius in heading move no point of the footprint by more than
    2 EDGE_STEP_M, so clearance >= margin + EDGE_STEP_M at every sample keeps it >=
    ``margin`` in between (the distance moves at most as fast as the points).  Sampled
    at 1 cm / 1 degree with no margin, a rotation in place by a door jamb let the
    4-module robot's corner (0.35 m out: 6 mm per degree) 0.65 mm into the wall.
    """
    out = np.zeros(max(len(poses) - 1, 0), dtype=bool)
    if len(poses) < 2:
        return out
    edge_rad = EDGE_STEP_M / max(checker.radius, EDGE_STEP_M)
    dense, seg_of = densify(poses, EDGE_STEP_M, edge_rad, return_segments=True)
    out[np.unique(seg_of[checker.collides(dense, margin + EDGE_STEP_M)])] = True
    return out


@overload
def densify(poses: FloatArray, step: float = ..., dtheta: float = ...,
            return_segments: Literal[False] = ...) -> FloatArray: ...


@overload
def densify(poses: FloatArray, step: float = ..., dtheta: float = ..., *,
            return_segments: Literal[True]) -> tuple[FloatArray, np.ndarray]: ...


def densify(poses: FloatArray, step: float = 0.01, dtheta: float = math.radians(1.0),
            return_segments: bool = False) -> FloatArray | tuple[FloatArray, np.ndarray]:
    """Linear SE(2) interpolation of a pose polyline with at most ``step`` [m] and
    ``dtheta`` [rad] between samples (headings must be continuous); shape (N', 3).

    With ``return_segments`` also the index of the polyline segment of each sample
    (the last sample, the polyline's end, counts to the last segment)."""
    p = np.asarray(poses, dtype=float)
    if len(p) < 2:
        return (p.copy(), np.zeros(len(p), dtype=int)) if return_segments else p.copy()
    d = np.diff(p, axis=0)
    n = np.maximum(1, np.ceil(np.maximum(np.hypot(d[:, 0], d[:, 1]) / step,
                                         np.abs(d[:, 2]) / dtheta)).astype(int))
    seg = np.repeat(np.arange(len(d)), n)
    frac = np.concatenate([np.arange(m) / m for m in n])
    out = np.vstack([p[seg] + frac[:, None] * d[seg], p[-1:]])
    if return_segments:
        return out, np.append(seg, len(d) - 1)
    return out


def plan_lattice(world_map: Map, footprint: FloatArray, start: FloatArray, goal: FloatArray,
                 cfg: LatticeConfig, checker: CollisionChecker | None = None,
                 lattice: Lattice | None = None, max_repairs: int = 20) -> FloatArray:
    """Lattice path (N, 3) from the node nearest ``start`` to the node nearest ``goal``,
    with the exact start and goal poses added at its ends; every move checked exactly.

    Raises
    ------
    NoValidPathCouldBeFound, PlannerTimedOut
    """
    checker = checker or CollisionChecker(world_map, footprint)
    lat = lattice or build_lattice(world_map, footprint, cfg, checker)
    nk = len(lat.headings)

    def snap(p: FloatArray) -> tuple[int, int, int]:
        # The nearest free node whose straight connection to p is collision-free.
        best: tuple[float, tuple[int, int, int]] | None = None
        i0 = round((p[0] - lat.xs[0]) / cfg.resolution)
        j0 = round((p[1] - lat.ys[0]) / cfg.resolution)
        k0 = round((p[2] % (2 * math.pi)) / (2 * math.pi / nk)) % nk
        cands = []
        for dj in range(-2, 3):
            for di in range(-2, 3):
                for dk in (0, 1, -1, 2, -2):
                    i, j, k = i0 + di, j0 + dj, (k0 + dk) % nk
                    if 0 <= j < len(lat.ys) and 0 <= i < len(lat.xs) and lat.free[k, j, i]:
                        cost = math.hypot(lat.xs[i] - p[0], lat.ys[j] - p[1]) + cfg.w_rot * abs(
                            math.remainder(lat.headings[k] - p[2], 2 * math.pi))
                        cands.append((cost, (i, j, k)))
        for cost, node in sorted(cands):
            q = np.array([lat.xs[node[0]], lat.ys[node[1]],
                          p[2] + math.remainder(lat.headings[node[2]] - p[2], 2 * math.pi)])
            if not segments_hit(checker, np.vstack([p, q])).any():
                best = (cost, node)
                break
        if best is None:
            raise NoValidPathCouldBeFound(
                f"pose ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) is free but has no free lattice "
                f"node nearby (resolution {cfg.resolution:g} m): try a finer resolution")
        return best[1]

    s_node, g_node = snap(start), snap(goal)
    banned: set[tuple[int, int]] = set()
    for _ in range(max_repairs + 1):
        nodes = search(lat, s_node, g_node, cfg, banned)
        poses = node_poses(lat, nodes)
        bad = [(nodes[a], nodes[a + 1]) for a in np.flatnonzero(segments_hit(checker, poses))]
        if not bad:
            break
        banned.update(bad)
    else:
        raise NoValidPathCouldBeFound("lattice path kept failing exact checks between nodes")
    # Exact start and goal with headings continuous with the lattice path.
    first = start.copy()
    first[2] = poses[0, 2] + math.remainder(start[2] - poses[0, 2], 2 * math.pi)
    last = goal.copy()
    last[2] = poses[-1, 2] + math.remainder(goal[2] - poses[-1, 2], 2 * math.pi)
    out = np.vstack([first, poses, last])
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(out, axis=0)) > 1e-12, axis=1)
    return out[keep]
