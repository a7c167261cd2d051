"""Exact collision and clearance of a convex robot footprint against a map.

All functions are vectorised over many poses: ``poses`` is (K, 3) ``[x, y, theta]`` in
{W}.  Distances are *signed*: positive is the Euclidean gap between the footprint and
the obstacle (exact), zero is touching, negative is overlap.  For overlap with polygons
the magnitude is the exact penetration depth; for ellipses and circles it is the
largest overlap along the footprint's edge normals (an upper bound on the depth;
:func:`polygon_ellipse_signed_distance` is exact for circles whose centre is inside) --
planning only uses the sign there.

Methods: polygon-polygon by separating axes (the maximum separation over both polygons'
edge normals is negative exactly when they overlap, and then equals minus the
penetration depth); when separated, the exact distance is the minimum vertex-to-edge
distance both ways.  Polygon-ellipse: overlap is decided exactly in the frame where the
ellipse is the unit disc (an affine map keeps the footprint a convex polygon); the gap
is the minimum over footprint vertices of the exact point-ellipse distance (Eberly's
bisection on the quartic's root) and over footprint edges of the distance to the
ellipse's support point along the edge normal (when it projects inside the edge).
Walls: the footprint is a convex polygon, so its extreme points along x and y are
vertices.  Circles in closed form: the footprint's distance to a circle is the centre's
distance to the footprint minus the radius.  :class:`CollisionChecker` first asks a
conservative broad phase (:mod:`triswerve.planning.broadphase`) and runs these exact
tests only on the poses it does not settle.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import ConfigError
from triswerve.planning.broadphase import ClearanceBound
from triswerve.planning.maps import EllipseObstacle, Map, PolygonObstacle
from triswerve.types import FloatArray


def footprint_at(footprint: ArrayLike, poses: ArrayLike) -> FloatArray:
    """Footprint vertices in {W} for each pose, shape (K, M, 2) (poses (K, 3) or (3,))."""
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    fp = np.asarray(footprint, dtype=float)
    # Component-wise (as :func:`~triswerve.geometry.transform_points`, without einsum):
    # this runs on every collision and clearance query.
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    fx, fy = fp[:, 0], fp[:, 1]
    return np.stack([c * fx - s * fy + p[:, :1], s * fx + c * fy + p[:, 1:2]], axis=-1)


def _edge_normals(poly: FloatArray) -> FloatArray:
    """Outward unit normals of CCW polygons (..., M, 2)."""
    d = np.roll(poly, -1, axis=-2) - poly
    n = np.stack([d[..., 1], -d[..., 0]], axis=-1)
    return n / np.hypot(d[..., 0], d[..., 1])[..., None]


def _point_segment_sqdist(px: FloatArray, py: FloatArray, ax: FloatArray, ay: FloatArray,
                          bx: FloatArray, by: FloatArray) -> FloatArray:
    """Squared distance from points ``(px, py)`` to segments ``(ax, ay)``-``(bx, by)``
    (broadcast), component-wise (a few times faster than vector einsum/norm)."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    t = np.clip((apx * abx + apy * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
    dx, dy = apx - t * abx, apy - t * aby
    return np.asarray(dx * dx + dy * dy)


def point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from points ``p`` (..., 2) to segments ``a``-``b`` (broadcast), [m]."""
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    return np.sqrt(_point_segment_sqdist(p[..., 0], p[..., 1], a[..., 0], a[..., 1],
                                         b[..., 0], b[..., 1]))


def _sat_separation(p: FloatArray, q: FloatArray) -> FloatArray:
    """Largest separation (K,) [m] of CCW convex polygons ``p`` (K, M, 2) from ``q``
    (V, 2) over both polygons' edge normals: minus the penetration depth when they
    overlap, and a lower bound on the gap when they do not (a projection's gap is no
    larger than the distance)."""
    nq = _edge_normals(q)  # (V, 2)
    bq = np.einsum("vi,vi->v", nq, q)  # support of q along its own normals
    # Along q's normals: min over p of n.p minus q's extent.
    sep_q = (np.einsum("kmi,vi->kmv", p, nq).min(axis=1) - bq).max(axis=1)
    np_ = _edge_normals(p)  # (K, M, 2)
    bp = np.einsum("kmi,kmi->km", np_, p)
    sep_p = (np.einsum("kmi,vi->kmv", np_, q).min(axis=2) - bp).max(axis=1)
    return np.asarray(np.maximum(sep_q, sep_p))


def _separated_gap(p: FloatArray, q: FloatArray) -> FloatArray:
    """Exact gap (K,) [m] of separated convex polygons ``p`` (K, M, 2) and ``q`` (V, 2):
    the minimum vertex-to-edge distance both ways."""
    qa, qb = q, np.roll(q, -1, axis=0)
    d1 = _point_segment_sqdist(p[:, :, None, 0], p[:, :, None, 1], qa[:, 0], qa[:, 1],
                               qb[:, 0], qb[:, 1]).min(axis=(1, 2))
    pa, pb = p[:, :, None], np.roll(p, -1, axis=1)[:, :, None]
    d2 = _point_segment_sqdist(q[:, 0], q[:, 1], pa[..., 0], pa[..., 1], pb[..., 0],
                               pb[..., 1]).min(axis=(1, 2))
    return np.sqrt(np.minimum(d1, d2))


def _signed_from_sep(p: FloatArray, q: FloatArray, sep: FloatArray) -> FloatArray:
    """Signed distance (K,) from the SAT separation ``sep``: ``sep`` itself where the
    polygons overlap, the exact gap (computed only there) where they do not."""
    out = np.array(sep, dtype=float)
    apart = np.flatnonzero(sep > 0)
    if len(apart):
        out[apart] = _separated_gap(p[apart], q)
    return out


def convex_polygons_signed_distance(p: FloatArray, q: FloatArray) -> FloatArray:
    """Signed distance between CCW convex polygons ``p`` (K, M, 2) and ``q`` (V, 2).

    Returns (K,) [m]: the gap when separated, minus the penetration depth when they
    overlap (both exact).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    return _signed_from_sep(p, q, _sat_separation(p, q))


def convex_polygons_overlap(p: FloatArray, q: FloatArray, tol: float = 0.0) -> np.ndarray:
    """Whether CCW convex polygons ``p`` (K, M, 2) and ``q`` (V, 2) overlap by more than
    ``tol`` [m] along every separating axis (boolean (K,)); cheaper than the distance."""
    return _sat_separation(p, q) < -tol


def point_ellipse_distance(points: FloatArray, e: EllipseObstacle, iters: int = 64) -> FloatArray:
    """Exact distance from points (..., 2) outside-or-on an ellipse to it [m] (0 inside).

    Eberly's method: in the ellipse frame the closest point is ``x_i = a_i^2 y_i /
    (t + a_i^2)`` for the root ``t >= 0`` of a monotone function, found by bisection.
    """
    y = (np.asarray(points, dtype=float) - e.center) @ e.rotation  # into the ellipse frame
    a0, a1 = float(e.radii[0]), float(e.radii[1])
    y0, y1 = np.abs(y[..., 0]), np.abs(y[..., 1])
    inside = (y0 / a0) ** 2 + (y1 / a1) ** 2 <= 1.0
    lo = np.zeros_like(y0)
    hi = np.sqrt((a0 * y0) ** 2 + (a1 * y1) ** 2)
    s0, s1 = a0 * a0, a1 * a1
    for _ in range(iters):
        t = 0.5 * (lo + hi)
        f = (a0 * y0 / (t + s0)) ** 2 + (a1 * y1 / (t + s1)) ** 2 - 1.0
        pos = f > 0
        lo = np.where(pos, t, lo)
        hi = np.where(pos, hi, t)
    t = 0.5 * (lo + hi)
    x0, x1 = s0 * y0 / (t + s0), s1 * y1 / (t + s1)
    d = np.hypot(y0 - x0, y1 - x1)
    return np.where(inside, 0.0, d)


def polygon_ellipse_overlap(p: FloatArray, e: EllipseObstacle) -> np.ndarray:
    """Whether convex polygons ``p`` (K, M, 2) overlap ellipse ``e`` (boolean (K,), exact).

    In the frame where the ellipse is the unit disc, overlap means the origin lies in the
    mapped polygon or closer than 1 to one of its edges; touching is not overlap.
    """
    u = ((p - e.center) @ e.rotation) / e.radii  # (K, M, 2) in the unit-disc frame
    ua, ub = u, np.roll(u, -1, axis=1)
    d = point_segment_distance(np.zeros(2), ua, ub).min(axis=1)
    cross = ua[..., 0] * ub[..., 1] - ua[..., 1] * ub[..., 0]  # CCW kept by the affine map
    origin_inside = np.all(cross >= 0, axis=1)
    return origin_inside | (d < 1.0 - 1e-12)


def polygon_ellipse_signed_distance(p: FloatArray, e: EllipseObstacle) -> FloatArray:
    """Signed distance between convex polygons ``p`` (K, M, 2) and ellipse ``e`` (K,) [m].

    Exact when separated; when overlapping, minus the largest overlap along the
    polygon's edge normals (an upper bound on the penetration depth).
    """
    overlap = polygon_ellipse_overlap(p, e)
    if e.radii[0] == e.radii[1]:
        # Circle: the signed distance of the centre to the polygon minus the radius is exact.
        c, r = e.center, float(e.radii[0])
        pa, pb = p, np.roll(p, -1, axis=1)
        dc = point_segment_distance(c, pa, pb).min(axis=1)
        n = _edge_normals(p)
        inside_val = (np.einsum("kmi,i->km", n, c) - np.einsum("kmi,kmi->km", n, p)).max(axis=1)
        centre_in = inside_val <= 0
        return np.where(centre_in, inside_val, dc) - r
    ev = e.shape_matrix
    n = _edge_normals(p)  # (K, M, 2)
    sn = np.sqrt(np.einsum("kmi,ij,kmj->km", n, ev, n))
    # Ellipse point extreme against each edge's outward normal, and the gap to that edge.
    sup = e.center - np.einsum("ij,kmj->kmi", ev, n) / sn[..., None]
    a, b = p, np.roll(p, -1, axis=1)
    gap = np.einsum("kmi,kmi->km", n, sup - a)
    ab = b - a
    t = np.einsum("kmi,kmi->km", sup - a, ab) / np.einsum("kmi,kmi->km", ab, ab)
    edge_d = np.where((t >= 0) & (t <= 1), np.abs(gap), np.inf).min(axis=1)
    vert_d = point_ellipse_distance(p, e).min(axis=1)
    dist = np.minimum(edge_d, vert_d)
    sep = (np.einsum("kmi,i->km", n, e.center) - sn - np.einsum("kmi,kmi->km", n, a)).max(axis=1)
    return np.where(overlap, np.minimum(sep, 0.0), dist)


def wall_clearance(world_map: Map, polys: FloatArray) -> FloatArray:
    """Signed distance from polygons (K, M, 2) to the map's walls (K,) [m]."""
    xmin, xmax, ymin, ymax = world_map.bounds
    x, y = polys[..., 0], polys[..., 1]
    return np.minimum.reduce([x.min(-1) - xmin, xmax - x.max(-1),
                              y.min(-1) - ymin, ymax - y.max(-1)])


class CollisionChecker:
    """Exact footprint-vs-map tests, batched over poses *and* obstacles.

    Built once per (map, footprint): polygon obstacles are padded to a common vertex
    count (the padding repeats a vertex and a half-plane, which changes no test) so one
    numpy expression handles all of them; ellipses likewise.
    """

    def __init__(self, world_map: Map, footprint: ArrayLike) -> None:
        self.map = world_map
        self.footprint = np.asarray(footprint, dtype=float)
        self.radius = float(np.max(np.linalg.norm(self.footprint, axis=1)))
        polys = world_map.polygons
        self.n_poly = len(polys)
        vmax = max((len(p.vertices) for p in polys), default=3)
        self.pv = np.zeros((self.n_poly, vmax, 2))
        self.pn = np.zeros((self.n_poly, vmax, 2))
        for i, p in enumerate(polys):
            v, n = p.vertices, p.normals
            k = len(v)
            self.pv[i, :k], self.pv[i, k:] = v, v[0]
            self.pn[i, :k], self.pn[i, k:] = n, n[0]
        self.pb = np.einsum("pvi,pvi->pv", self.pn, self.pv)
        self.pbox = np.column_stack([self.pv[..., 0].min(1), self.pv[..., 0].max(1),
                                     self.pv[..., 1].min(1), self.pv[..., 1].max(1)])
        # Vertices of padded polygons must give edges from the true last vertex back to v0.
        self.pv_next = np.roll(self.pv, -1, axis=1)
        for i, p in enumerate(polys):
            self.pv_next[i, len(p.vertices) - 1:] = p.vertices[0]
        ells = world_map.ellipses
        self.ellipses = ells
        self.n_ell = len(ells)
        self.ec = np.array([e.center for e in ells]).reshape(-1, 2)
        self.er = np.array([e.radii for e in ells]).reshape(-1, 2)
        self.erot = np.array([e.rotation for e in ells]).reshape(-1, 2, 2)
        self.eshape = np.array([e.shape_matrix for e in ells]).reshape(-1, 2, 2)
        self.emax = self.er.max(axis=1) if self.n_ell else np.zeros(0)
        self._boxes = [o.bbox() for o in world_map.obstacles]
        # Column order of :meth:`distances`: the map's obstacle order.
        kinds = [isinstance(o, PolygonObstacle) for o in world_map.obstacles]
        pi = iter(range(self.n_poly))
        ei = iter(range(self.n_poly, self.n_poly + self.n_ell))
        self._order = np.array([next(pi) if k else next(ei) for k in kinds], dtype=int)
        self.grid = world_map.grid
        self._bound: ClearanceBound | None = None
        # Circles have a closed-form test (:meth:`_circle_hits`); the other ellipses go
        # through a checker of their own.
        self._circ = self.er[:, 0] == self.er[:, 1] if self.n_ell else np.zeros(0, dtype=bool)
        true_ell = tuple(e for e, c in zip(ells, self._circ, strict=True) if not c)
        self._ellipses_only: CollisionChecker | None = None
        if true_ell:
            self._ellipses_only = self if len(true_ell) == self.n_ell else CollisionChecker(
                Map(world_map.name, world_map.bounds, true_ell, source=world_map.source),
                self.footprint)
        # The footprint's outward unit normals and supports along them, in {B}.
        self._fn = _edge_normals(self.footprint)
        self._fb = np.einsum("mi,mi->m", self._fn, self.footprint)

    def describe(self, column: int) -> str:
        """What column ``column`` of :meth:`distances` is (``"obstacle 3 (polygon)"``,
        ``"the occupied cells"``, ``"the walls"``)."""
        n = len(self.map.obstacles)
        if column < n:
            return f"obstacle {column} ({self.map.obstacles[column].kind})"
        return "the occupied cells" if self.grid is not None and column == n else "the walls"

    # -- polygons ---------------------------------------------------------------------
    def _poly_sep(self, x: FloatArray) -> FloatArray:
        """SAT separation (K, P) of footprints x (K, M, 2) from every polygon."""
        # Matrix products (BLAS) rather than einsum: several times faster at these sizes.
        k, m = x.shape[:2]
        p, v = self.pn.shape[:2]
        pn, pv = self.pn.reshape(-1, 2).T, self.pv.reshape(-1, 2).T
        proj = (x.reshape(-1, 2) @ pn).reshape(k, m, p, v)
        sep_q = (proj.min(axis=1) - self.pb[None]).max(axis=2)
        n = _edge_normals(x)
        bp = np.einsum("kmi,kmi->km", n, x)
        proj = (n.reshape(-1, 2) @ pv).reshape(k, m, p, v)
        sep_p = (proj.min(axis=3) - bp[:, :, None]).max(axis=1)
        return np.maximum(sep_q, sep_p)

    def _poly_hits(self, p: FloatArray, x: FloatArray, margin: float) -> np.ndarray:
        """Whether footprints x (K, M, 2) at poses p (K, 3) come closer than ``margin`` to
        a polygon by the SAT separation (boolean (K,)); only the (pose, polygon) pairs
        whose bounding-box distance minus the circumradius is below the margin are
        tested (the others cannot be that close)."""
        b = self.pbox
        dx = np.maximum(np.maximum(b[None, :, 0] - p[:, None, 0], p[:, None, 0] - b[None, :, 1]),
                        0.0)
        dy = np.maximum(np.maximum(b[None, :, 2] - p[:, None, 1], p[:, None, 1] - b[None, :, 3]),
                        0.0)
        k, o = np.nonzero(np.hypot(dx, dy) - self.radius < margin)
        hit = np.zeros(len(p), dtype=bool)
        if len(k) == 0:
            return hit
        hit[k[self._pair_sep(p[k], x[k], o) < margin]] = True
        return hit

    def _pair_sep(self, p: FloatArray, xs: FloatArray, o: np.ndarray) -> FloatArray:
        """SAT separation (n,) of footprints ``xs`` (n, M, 2) at poses ``p`` (n, 3) from
        polygons ``o`` (n,), pair by pair (component-wise: einsum is slow at these sizes;
        the footprint's normals and supports are its body-frame ones rotated)."""
        pn, pv = self.pn[o], self.pv[o]
        xx, xy = xs[:, :, None, 0], xs[:, :, None, 1]
        sep_q = (xx * pn[:, None, :, 0] + xy * pn[:, None, :, 1]).min(axis=1) - self.pb[o]
        c, s = np.cos(p[:, 2])[:, None, None], np.sin(p[:, 2])[:, None, None]
        nx, ny = self._fn[None, :, None, 0], self._fn[None, :, None, 1]
        wx, wy = c * nx - s * ny, s * nx + c * ny  # (n, M, 1)
        qx = pv[:, None, :, 0] - p[:, None, None, 0]
        qy = pv[:, None, :, 1] - p[:, None, None, 1]
        sep_p = (wx * qx + wy * qy).min(axis=2) - self._fb[None, :]
        return np.asarray(np.maximum(sep_q.max(axis=1), sep_p.max(axis=1)))

    def _poly_dist(self, x: FloatArray) -> FloatArray:
        """Signed distance (K, P) of footprints x (K, M, 2) to every polygon."""
        sep = self._poly_sep(x)
        d1 = point_segment_distance(x[:, None, :, None, :], self.pv[None, :, None],
                                    self.pv_next[None, :, None]).min(axis=(2, 3))
        xa, xb = x, np.roll(x, -1, axis=1)
        d2 = point_segment_distance(self.pv[None, :, :, None, :], xa[:, None, None],
                                    xb[:, None, None]).min(axis=(2, 3))
        return np.where(sep > 0, np.minimum(d1, d2), sep)

    # -- ellipses ---------------------------------------------------------------------
    def _ell_overlap(self, x: FloatArray, scale: FloatArray | None = None) -> np.ndarray:
        """Exact overlap (K, E) of footprints x (K, M, 2) with every ellipse (scaled about
        its centre by ``scale`` (E,), if given)."""
        u = np.einsum("kemi,eij->kemj", x[:, None] - self.ec[None, :, None], self.erot)
        er = self.er if scale is None else self.er * scale[:, None]
        u = u / er[None, :, None]
        ua, ub = u, np.roll(u, -1, axis=2)
        d = point_segment_distance(np.zeros(2), ua, ub).min(axis=2)
        cross = ua[..., 0] * ub[..., 1] - ua[..., 1] * ub[..., 0]
        return np.all(cross >= 0, axis=2) | (d < 1.0 - 1e-12)

    def _ell_dist(self, x: FloatArray) -> FloatArray:
        """Signed distance (K, E) of footprints x (K, M, 2) to every ellipse."""
        overlap = self._ell_overlap(x)
        n = _edge_normals(x)  # (K, M, 2)
        sn = np.sqrt(np.einsum("kmi,eij,kmj->kem", n, self.eshape, n))
        sup = self.ec[None, :, None] - np.einsum("eij,kmj->kemi", self.eshape, n) / sn[..., None]
        a, b = x[:, None], np.roll(x, -1, axis=1)[:, None]
        gap = np.einsum("kmi,kemi->kem", n, sup - a)
        ab = b - a
        t = np.einsum("kemi,kemi->kem", sup - a, ab) / np.einsum("kemi,kemi->kem", ab, ab)
        edge_d = np.where((t >= 0) & (t <= 1), np.abs(gap), np.inf).min(axis=2)
        # Point-ellipse distances of the footprint vertices, Eberly's bisection.
        y = np.einsum("kemi,eij->kemj", x[:, None] - self.ec[None, :, None], self.erot)
        y0, y1 = np.abs(y[..., 0]), np.abs(y[..., 1])
        # Circles in closed form; true ellipses by bisection.
        vd_all = np.maximum(np.hypot(y0, y1) - self.er[None, :, None, 0], 0.0)
        ell = self.er[:, 0] != self.er[:, 1]
        if ell.any():
            y0e, y1e = y0[:, ell], y1[:, ell]
            er = self.er[ell]  # (a boolean and an integer index together would move axes)
            a0, a1 = er[None, :, None, 0], er[None, :, None, 1]
            s0, s1 = a0 * a0, a1 * a1
            lo = np.zeros_like(y0e)
            hi = np.sqrt((a0 * y0e) ** 2 + (a1 * y1e) ** 2)
            for _ in range(60):
                t = 0.5 * (lo + hi)
                pos = (a0 * y0e / (t + s0)) ** 2 + (a1 * y1e / (t + s1)) ** 2 > 1.0
                lo = np.where(pos, t, lo)
                hi = np.where(pos, hi, t)
            t = 0.5 * (lo + hi)
            vd_all[:, ell] = np.hypot(y0e - s0 * y0e / (t + s0), y1e - s1 * y1e / (t + s1))
        vd = vd_all.min(axis=2)
        dist = np.minimum(edge_d, vd)
        sep = (np.einsum("kmi,ei->kem", n, self.ec) - sn
               - np.einsum("kmi,kmi->km", n, x)[:, None]).max(axis=2)
        return np.where(overlap, np.minimum(sep, 0.0), dist)

    # -- public -----------------------------------------------------------------------
    def distances(self, poses: ArrayLike) -> FloatArray:
        """Signed distances (K, n_obstacles + 1) [m]: each obstacle (map order), then walls
        (with an occupancy grid: (K, n_obstacles + 2), the grid's cells before the walls;
        see :meth:`describe`)."""
        x = footprint_at(self.footprint, poses)
        cols = [np.zeros((len(x), 0))]
        if self.n_poly:
            cols.append(self._poly_dist(x))
        if self.n_ell:
            cols.append(self._ell_dist(x))
        d = np.concatenate(cols, axis=1)[:, self._order]
        extra = [] if self.grid is None else [self.grid.signed_distance(x)[:, None]]
        return np.concatenate([d, *extra, wall_clearance(self.map, x)[:, None]], axis=1)

    @property
    def bound(self) -> ClearanceBound:
        """The broad phase (:class:`~triswerve.planning.broadphase.ClearanceBound`),
        built on first use."""
        if self._bound is None:
            self._bound = ClearanceBound(self.map, self.footprint)
        return self._bound

    def clearance(self, poses: ArrayLike, cap: float = math.inf) -> FloatArray:
        """Minimum signed distance from the footprint to any obstacle or wall (K,) [m].

        Exact wherever it is >= 0 and below ``cap`` [m] (> 0); where the clearance is at
        least ``cap`` the value may be a lower bound >= ``cap`` instead (the broad phase
        of :attr:`bound` settles those poses without exact distances).  An obstacle's
        exact distance is only computed for the poses it could be the nearest for: lower
        bounds first (the distance from the pose to the obstacle's bounding box minus the
        footprint's circumradius; for polygons also the separating-axis gap), then each
        pose's obstacle of the smallest bound, then the others whose bound is below the
        best so far.  So a negative value says "in collision" but may understate the
        deepest overlap; use :meth:`distances` for every obstacle's signed distance.
        """
        if not cap > 0:
            raise ConfigError(f"cap: expected a positive number [m], got {cap!r}")
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        if math.isfinite(cap) and len(p):
            lb = self.bound.lower_bound(p, cap)
            far = lb >= cap
            if far.any():
                out = lb.copy()
                near = ~far
                if near.any():
                    out[near] = self._clearance(p[near])
                if self.grid is not None:
                    out[far] = np.minimum(out[far], self.grid.signed_distance(
                        footprint_at(self.footprint, p[far]), cap=cap + 1e-9))
                return out
        return self._clearance(p)

    def _clearance(self, p: FloatArray) -> FloatArray:
        """Exact :meth:`clearance` of poses (K, 3)."""
        x = footprint_at(self.footprint, p)
        best = wall_clearance(self.map, x)
        if self.grid is not None:
            best = np.minimum(best, self.grid.signed_distance(x))
        # Lower bounds first (bounding box minus circumradius; for polygons also the SAT
        # separation, exact where negative); then the exact distance of each pose's most
        # promising obstacle; last, exact distances only where a bound is below the best.
        n_ob = len(self.map.obstacles)
        lb = np.full((len(p), n_ob), np.inf)
        seps: dict[int, tuple[np.ndarray, FloatArray]] = {}
        for o, (ob, box) in enumerate(zip(self.map.obstacles, self._boxes, strict=True)):
            dx = np.maximum(np.maximum(box[0] - p[:, 0], p[:, 0] - box[1]), 0.0)
            dy = np.maximum(np.maximum(box[2] - p[:, 1], p[:, 1] - box[3]), 0.0)
            bd = np.hypot(dx, dy) - self.radius
            sel = np.flatnonzero(bd < best)
            if len(sel) == 0:
                continue
            if isinstance(ob, PolygonObstacle):
                sep = _sat_separation(x[sel], ob.vertices)
                seps[o] = (sel, sep)
                lb[sel, o] = np.maximum(bd[sel], sep)
            else:
                lb[sel, o] = bd[sel]
        done = np.zeros(lb.shape, dtype=bool)

        def exact(o: int, rows: np.ndarray) -> None:
            ob = self.map.obstacles[o]
            if isinstance(ob, PolygonObstacle):
                sel, sep = seps[o]
                d = _signed_from_sep(x[rows], ob.vertices, sep[np.searchsorted(sel, rows)])
            else:
                d = polygon_ellipse_signed_distance(x[rows], ob)
            best[rows] = np.minimum(best[rows], d)
            done[rows, o] = True

        if n_ob:
            first = np.argmin(lb, axis=1)
            for o in range(n_ob):
                rows = np.flatnonzero((first == o) & (lb[:, o] < best))
                if len(rows):
                    exact(o, rows)
            for o in range(n_ob):
                rows = np.flatnonzero((lb[:, o] < best) & ~done[:, o])
                if len(rows):
                    exact(o, rows)
        return best

    def collides(self, poses: ArrayLike, margin: float = 0.0) -> np.ndarray:
        """Whether the footprint comes closer than ``margin`` [m] to an obstacle or wall
        (boolean (K,)).  With ``margin = 0`` this is the exact overlap test (touching is
        free); with a margin, polygons use the separating-axis gap (conservative; only for
        the polygons whose bounding box is within the margin plus the circumradius of the
        pose), ellipses and grid cells the exact distance.  Poses the broad phase
        (:attr:`bound`) proves farther than ``margin`` from every obstacle and wall skip
        the exact tests (the grid's cells are still tested)."""
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        if margin < 0 or len(p) == 0:
            return self._collides(p, margin)
        near = self.bound.lower_bound(p, margin) <= margin
        if near.all():
            return self._collides(p, margin)
        hit = np.zeros(len(p), dtype=bool)
        if near.any():
            hit[near] = self._collides(p[near], margin)
        if self.grid is not None:
            far = np.flatnonzero(~near)
            hit[far] = self.grid.signed_distance(footprint_at(self.footprint, p[far]),
                                                 cap=margin + 1e-9) < margin
        return hit

    def _collides(self, p: FloatArray, margin: float) -> np.ndarray:
        """:meth:`collides` without the broad phase, for poses (K, 3)."""
        x = footprint_at(self.footprint, p)
        hit = wall_clearance(self.map, x) < margin
        if self.n_poly:
            hit |= self._poly_hits(p, x, margin)
        if self.grid is not None and not hit.all():
            free = ~hit
            # Only "closer than the margin?" is asked: the search stops at the margin.
            hit[free] = self.grid.signed_distance(x[free], cap=margin + 1e-9) < margin
        if self._circ.any():
            rest = np.flatnonzero(~hit)
            hit[rest] = self._circle_hits(p[rest], margin)
        ell = self._ellipses_only
        if ell is not None:
            near = (np.linalg.norm(p[:, None, :2] - ell.ec[None], axis=-1)
                    < self.radius + ell.emax[None] + margin).any(axis=1)
            near &= ~hit  # poses already hitting need no ellipse test
            if near.any():
                xs = x[near]
                if margin <= 0:
                    sub = ell._ell_overlap(xs).any(axis=1)
                else:
                    # E + disc(margin) lies inside E scaled by (1 + margin / b) (E holds the
                    # disc of its smaller semi-axis b): footprints clear of the scaled
                    # ellipses keep the margin; only the others need the exact distance.
                    sub = np.asarray(ell._ell_overlap(xs, 1.0 + margin / ell.er.min(axis=1))
                                     .any(axis=1))
                    if sub.any():
                        sub[sub] = (ell._ell_dist(xs[sub]) < margin).any(axis=1)
                hit[near] |= sub
        return hit

    def _circle_hits(self, p: FloatArray, margin: float) -> np.ndarray:
        """Whether the footprint at poses p (K, 3) comes closer than ``margin`` to a circle
        (exact: the footprint's distance to a circle is its centre's distance to the
        footprint minus the radius; computed in {B}, where the footprint is fixed)."""
        hit = np.zeros(len(p), dtype=bool)
        ec, rad = self.ec[self._circ], self.er[self._circ, 0]
        d = np.hypot(ec[None, :, 0] - p[:, None, 0], ec[None, :, 1] - p[:, None, 1])
        k, o = np.nonzero(d - rad[None] - self.radius < margin)
        if len(k) == 0:
            return hit
        c, s = np.cos(p[k, 2]), np.sin(p[k, 2])
        dx, dy = ec[o, 0] - p[k, 0], ec[o, 1] - p[k, 1]
        ux, uy = (c * dx + s * dy)[:, None], (-s * dx + c * dy)[:, None]  # centre in {B}
        inside = np.all(ux * self._fn[:, 0] + uy * self._fn[:, 1] <= self._fb, axis=1)
        a, b = self.footprint, np.roll(self.footprint, -1, axis=0)
        gap = np.sqrt(_point_segment_sqdist(ux, uy, a[:, 0], a[:, 1], b[:, 0], b[:, 1])
                      .min(axis=1)) - rad[o]
        # (a negative margin asks for overlap, as the ellipse test answers it)
        hit[k[inside | (gap < max(margin, 0.0))]] = True
        return hit


def obstacle_distances(world_map: Map, footprint: ArrayLike, poses: ArrayLike) -> FloatArray:
    """Signed distance from the footprint at each pose to every obstacle and the walls.

    Returns
    -------
    array (K, n_obstacles + 1)
        Column i is obstacle i of the map (file order), the last column the walls [m].
    """
    return CollisionChecker(world_map, footprint).distances(poses)


def clearance(world_map: Map, footprint: ArrayLike, poses: ArrayLike) -> FloatArray:
    """Minimum signed distance from the footprint to any obstacle or wall, (K,) [m]."""
    return CollisionChecker(world_map, footprint).clearance(poses)


def in_collision(world_map: Map, footprint: ArrayLike, poses: ArrayLike) -> np.ndarray:
    """Whether the footprint overlaps an obstacle or crosses a wall (boolean (K,)).

    Touching (zero distance) is not a collision.
    """
    return CollisionChecker(world_map, footprint).collides(poses)


def footprint_width(footprint: ArrayLike, directions: ArrayLike) -> FloatArray:
    """Width [m] of the footprint across unit directions ``phi`` [rad] in {B} (extent of
    its projection on the direction)."""
    fp = np.asarray(footprint, dtype=float)
    phi = np.asarray(directions, dtype=float)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    proj = u @ fp.T
    return proj.max(axis=-1) - proj.min(axis=-1)


def min_width(footprint: ArrayLike) -> tuple[float, float]:
    """The footprint's smallest width [m] over all directions and the direction [rad] in
    {B} across which it is attained (exact: a convex polygon's minimum width is an
    altitude over one of its edges)."""
    fp = np.asarray(footprint, dtype=float)
    n = _edge_normals(fp)
    phi = np.arctan2(n[:, 1], n[:, 0])
    w = footprint_width(fp, phi)
    i = int(np.argmin(w))
    return float(w[i]), float(phi[i])


def max_width(footprint: ArrayLike) -> float:
    """The footprint's largest width [m] (its diameter: the longest vertex pair)."""
    fp = np.asarray(footprint, dtype=float)
    return float(np.max(np.linalg.norm(fp[:, None] - fp[None], axis=-1)))
