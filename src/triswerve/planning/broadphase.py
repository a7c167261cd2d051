"""A conservative broad phase for footprint clearance: a map distance field and discs.

The exact footprint tests (:mod:`triswerve.planning.collision`) cost a separating-axis
test and vertex-to-edge distances against every nearby obstacle.  Most poses a planner
asks about are far from everything, and for those a cheap *lower bound* on the clearance
already settles the question.  :class:`ClearanceBound` gives one:

* ``field``: for every node of a grid of spacing :data:`FIELD_STEP_M` over the map, a
  lower bound of the distance from the node to the nearest obstacle or wall, capped at
  :data:`FIELD_CAP_M` (exact point-to-polygon distances; an ellipse by its circumscribed
  polygon, which contains it, so the distance to it is a lower bound; circles exactly).
  The distance to a set is 1-Lipschitz, so at any point ``q`` it is at least
  ``field[n] - |q - n|`` for the node ``n`` nearest ``q``.
* Discs that cover the footprint: if discs ``(c_i, r_i)`` cover it, every obstacle
  point within ``delta`` of the footprint is within ``r_i + delta`` of some ``c_i``, so
  the clearance is at least ``min_i d(c_i) - r_i`` (and an overlapping footprint gets a
  bound <= 0).  Level 1 is one disc about the pose origin (radius: the farthest vertex),
  one lookup per pose; level 2, for the poses level 1 does not settle, a few smaller
  discs (:data:`COVER_DISCS`, centres by k-means over samples of the footprint, each
  radius the farthest point of the footprint's part nearest that centre).

Occupancy-grid cells are not part of the field: the grid has its own exact test.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from triswerve.planning.maps import EllipseObstacle, Map
from triswerve.types import FloatArray

FIELD_STEP_M = 0.02
"""Node spacing of the distance field [m]."""
FIELD_CAP_M = 0.4
"""Largest distance the field holds [m] (beyond it, this lower bound)."""
COVER_DISCS = 6
"""Discs of the level-2 cover of the footprint."""
_ELLIPSE_SIDES = 48


def _polygon_signed_distance(px: FloatArray, py: FloatArray, poly: FloatArray,
                             below: FloatArray) -> FloatArray:
    """Signed distance of grid points (``px`` (1, nx), ``py`` (ny, 1)) to a CCW convex
    polygon (negative inside: minus the distance to the boundary), exact where it is
    below ``below`` (ny, nx), elsewhere a lower bound >= ``below``.

    The largest half-plane value ``h`` is exact inside and a lower bound outside (exact
    beside the edges, short of the truth off the corners); only points with ``0 < h <
    below`` need the distances to the edges."""
    d = np.roll(poly, -1, axis=0) - poly
    nrm = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.hypot(d[:, 0], d[:, 1])[:, None]
    off = np.einsum("ij,ij->i", nrm, poly)
    h = np.full(np.broadcast_shapes(np.shape(px), np.shape(py)), -np.inf)
    for (nx_, ny_), o in zip(nrm, off, strict=True):
        np.maximum(h, px * nx_ + py * ny_ - o, out=h)
    jj, ii = np.nonzero((h > 0.0) & (h < below))
    if len(jj):
        qx, qy = px[0, ii], py[jj, 0]
        best = np.full(len(jj), np.inf)
        for (ax, ay), (ex, ey) in zip(poly, d, strict=True):
            apx, apy = qx - ax, qy - ay
            t = np.clip((apx * ex + apy * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            dx, dy = apx - t * ex, apy - t * ey
            np.minimum(best, dx * dx + dy * dy, out=best)
        h[jj, ii] = np.sqrt(best)
    return h


class ClearanceBound:
    """Cheap lower bounds of a footprint's clearance on a map (see the module notes).

    Parameters
    ----------
    world_map : Map
        The map: its walls and obstacles (not its occupancy grid).
    footprint : array (M, 2)
        The footprint, a CCW convex polygon in {B}.
    """

    def __init__(self, world_map: Map, footprint: FloatArray) -> None:
        fp = np.asarray(footprint, dtype=float)
        xmin, xmax, ymin, ymax = world_map.bounds
        h = FIELD_STEP_M
        nx = math.ceil((xmax - xmin) / h) + 1
        ny = math.ceil((ymax - ymin) / h) + 1
        xs: FloatArray = xmin + h * np.arange(nx, dtype=np.float64)
        ys: FloatArray = ymin + h * np.arange(ny, dtype=np.float64)
        gx, gy = xs[None, :], ys[:, None]
        # Walls: the distance to the outside of the rectangle (negative beyond it).
        field = np.minimum(np.minimum(gx - xmin, xmax - gx), np.minimum(gy - ymin, ymax - gy))
        field = np.minimum(field, FIELD_CAP_M)
        for ob in world_map.obstacles:
            if isinstance(ob, EllipseObstacle):
                if ob.radii[0] == ob.radii[1]:
                    poly = None
                else:
                    poly = ob.boundary(_ELLIPSE_SIDES, circumscribed=True)
            else:
                poly = ob.vertices
            bx0, bx1, by0, by1 = ob.bbox()
            i0, i1 = np.searchsorted(xs, [bx0 - FIELD_CAP_M, bx1 + FIELD_CAP_M])
            j0, j1 = np.searchsorted(ys, [by0 - FIELD_CAP_M, by1 + FIELD_CAP_M])
            if i0 < i1 and j0 < j1:
                px, py = xs[i0:i1][None, :], ys[j0:j1][:, None]  # (1, nx), (ny, 1)
                if poly is None:
                    assert isinstance(ob, EllipseObstacle)
                    d = np.hypot(px - ob.center[0], py - ob.center[1]) - float(ob.radii[0])
                else:
                    d = _polygon_signed_distance(px, py, poly, field[j0:j1, i0:i1])
                np.minimum(field[j0:j1, i0:i1], d, out=field[j0:j1, i0:i1])
        self.field = field
        self._flat = field.reshape(-1)
        self.x0, self.y0, self.h = float(xmin), float(ymin), h
        self._inv_h = 1.0 / h
        self.nx, self.ny = nx, ny
        self.radius = float(np.max(np.linalg.norm(fp, axis=1)))
        fpc = np.ascontiguousarray(fp, dtype=np.float64)
        self.centres, self.radii = _cached_cover(fpc.tobytes(), len(fpc), COVER_DISCS)

    def _at(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Lower bound of the distance field at points (broadcast arrays)."""
        # ufuncs rather than np.clip: this runs on every query, mostly small ones.
        i = ((x - self.x0) * self._inv_h + 0.5).astype(np.intp)
        j = ((y - self.y0) * self._inv_h + 0.5).astype(np.intp)
        np.minimum(np.maximum(i, 0, out=i), self.nx - 1, out=i)
        np.minimum(np.maximum(j, 0, out=j), self.ny - 1, out=j)
        off = np.hypot(x - (self.x0 + self.h * i), y - (self.y0 + self.h * j))
        out: FloatArray = self._flat[j * self.nx + i] - off
        return out

    def lower_bound(self, poses: FloatArray, above: float) -> FloatArray:
        """A lower bound of the footprint's clearance to the walls and obstacles at each
        pose (K, 3) [m], good enough to tell whether it exceeds ``above`` [m]: rows whose
        one-disc bound already exceeds ``above`` get that bound, the others the larger of
        it and the disc cover's (<= 0 where the footprint may overlap something)."""
        p = np.asarray(poses, dtype=float)
        lb = self._at(p[:, 0], p[:, 1]) - self.radius
        rows = np.flatnonzero(lb <= above)
        if len(rows) == 0:
            return lb
        q = p[rows]
        c, s = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
        bx, by = self.centres[:, 0], self.centres[:, 1]
        wx = q[:, :1] + c * bx - s * by
        wy = q[:, 1:2] + s * bx + c * by
        lb2 = (self._at(wx, wy) - self.radii).min(axis=1)
        lb[rows] = np.maximum(lb[rows], lb2)
        return lb


def _clip(poly: FloatArray, a: FloatArray, b: float) -> FloatArray:
    """The convex polygon ``poly`` (V, 2) cut to the half-plane ``a . x <= b``."""
    out = []
    f = poly @ a - b
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if f[i] <= 0.0:
            out.append(poly[i])
        if f[i] * f[j] < 0.0:
            out.append(poly[i] + (poly[j] - poly[i]) * (f[i] / (f[i] - f[j])))
    return np.array(out).reshape(-1, 2)


@lru_cache(maxsize=64)
def _cached_cover(fp_bytes: bytes, n: int, k: int) -> tuple[FloatArray, FloatArray]:
    """:func:`_disc_cover` of a footprint given as its bytes (a pure function of the
    footprint, ~5 ms: computed once per footprint, not per planner)."""
    centres, radii = _disc_cover(np.frombuffer(fp_bytes, dtype=np.float64).reshape(n, 2), k)
    centres.setflags(write=False)
    radii.setflags(write=False)
    return centres, radii


def _disc_cover(fp: FloatArray, k: int) -> tuple[FloatArray, FloatArray]:
    """``k`` discs (centres (k, 2), radii (k,)) whose union holds the convex polygon
    ``fp``: centres by k-means over samples of the polygon (a 40 x 40 grid), each
    radius exact: the farthest vertex of the part of the polygon nearest that centre (the
    polygon cut by the bisectors to the other centres; those parts cover it)."""
    lo, hi = fp.min(axis=0), fp.max(axis=0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 40), np.linspace(lo[1], hi[1], 40))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    d = np.roll(fp, -1, axis=0) - fp
    inside = np.all(d[:, 0] * (pts[:, 1:2] - fp[:, 1]) - d[:, 1] * (pts[:, :1] - fp[:, 0])
                    >= 0.0, axis=1)
    pts = np.vstack([pts[inside], fp])
    # Deterministic start: the vertices and edge midpoints, then the centroid, in turn.
    seeds = np.vstack([fp, 0.5 * (fp + np.roll(fp, -1, axis=0)), fp.mean(axis=0)[None]])
    centres = seeds[np.linspace(0, len(seeds) - 1, min(k, len(seeds))).round().astype(int)]
    for _ in range(20):
        lab = np.argmin(np.linalg.norm(pts[:, None] - centres[None], axis=-1), axis=1)
        centres = np.array([pts[lab == i].mean(axis=0) if np.any(lab == i) else centres[i]
                            for i in range(len(centres))])
    radii = np.zeros(len(centres))
    for i, c in enumerate(centres):
        cell = fp
        for j, o in enumerate(centres):
            if j != i and len(cell):
                cell = _clip(cell, 2.0 * (o - c), float(o @ o - c @ c))
        if len(cell):
            radii[i] = float(np.max(np.linalg.norm(cell - c, axis=1))) * (1.0 + 1e-12) + 1e-12
    return centres, radii
