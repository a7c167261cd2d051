"""Planar path geometry: arc length, robust signed curvature, smoothing, resampling.

Two curvature estimates live here, each for its own job:

* :func:`curvature` estimates the curvature of *raw points* (noisy, unevenly spaced) by a
  **local circle fit in arc length**: around each point, every point within ``window``
  metres of arc length (and at least its two neighbours) is fitted by least squares with
  a circle written in the point's local frame as ``w = A (u^2 + w^2) + B u + D``.  That
  form is exact for circles of any radius and for straight lines (A = 0), so sampled
  circles give 1/r whatever their sampling density; a larger window averages noise out
  (curvature noise falls like ``sigma / window^2``) at the price of blurring changes of
  curvature shorter than the window.  :func:`smooth_points` projects each point onto its
  fitted circle (a local-regression smoother with the same window).
* :class:`PathGeometry` is the curve a trajectory follows: an interpolating cubic spline
  in chord length through the (optionally smoothed) points, with Bessel end tangents,
  re-parametrised by its own arc length.  Its curvature is computed analytically from
  the spline's derivatives, so it is exactly that of the path the reference follows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import BSpline, CubicHermiteSpline, PchipInterpolator, make_interp_spline

from triswerve.bounds import MAX_COORDINATE
from triswerve.errors import TrajectoryError
from triswerve.geometry import wrap_angle
from triswerve.types import FloatArray

_DUPLICATE_TOL = 1e-9
"""Points closer than this to their predecessor [m] are treated as the same point."""


def as_points(xy: ArrayLike, what: str = "path") -> FloatArray:
    """Validate an (M, 2) array of finite [x, y] points [m]."""
    try:
        a = np.asarray(xy, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"{what}: expected an (M, 2) array of numbers") from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise TrajectoryError(f"{what}: expected an (M, 2) array of [x, y], got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise TrajectoryError(f"{what}: point {bad} is not finite: {a[bad].tolist()}")
    if np.any(np.abs(a) > MAX_COORDINATE):
        bad = int(np.argwhere(np.abs(a) > MAX_COORDINATE)[0, 0])
        raise TrajectoryError(f"{what}: point {bad} {a[bad].tolist()} is beyond "
                              f"+-{MAX_COORDINATE:g} m; is the path in metres?")
    return a


def distinct_mask(xy: FloatArray, tol: float = _DUPLICATE_TOL) -> np.ndarray:
    """Boolean mask (M,) keeping each point that differs from the last kept one."""
    keep = np.ones(len(xy), dtype=bool)
    last = xy[0]
    for i in range(1, len(xy)):
        if np.hypot(*(xy[i] - last)) <= tol:
            keep[i] = False
        else:
            last = xy[i]
    return keep


def arc_length(xy: ArrayLike) -> FloatArray:
    """Cumulative chord length along the points [m], shape (M,), starting at 0."""
    a = np.asarray(xy, dtype=float)
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(a, axis=0).T))])


def _local_circles(
    xy: FloatArray, window: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Fit a circle around each point.

    Returns signed curvature (M,), each point projected onto its circle (M, 2), and the
    window's direction of travel (M, 2, unit vectors).
    """
    m = len(xy)
    if m < 3:
        d = np.diff(xy, axis=0)
        d = np.repeat(d / np.linalg.norm(d, axis=1, keepdims=True), m, axis=0)[:m]
        return np.zeros(m), xy.copy(), d
    s = arc_length(xy)
    i = np.arange(m)
    gaps = np.diff(s)
    # Each window reaches at least its farther neighbour and 1.5 median spacings: a
    # cluster of nearly coincident points alone would fix a circle badly.
    reach = np.maximum(np.r_[gaps, 0.0], np.r_[0.0, gaps])
    half = np.maximum(np.maximum(window, reach), 1.5 * float(np.median(gaps)))
    lo = np.searchsorted(s, s - half, side="left")
    hi = np.searchsorted(s, s + half, side="right") - 1
    # At least the two neighbours (three points define a circle); one-sided at the ends.
    lo = np.clip(np.minimum(lo, i - 1), 0, m - 1)
    hi = np.clip(np.maximum(hi, i + 1), 0, m - 1)
    hi = np.where(lo == 0, np.maximum(hi, 2), hi)
    lo = np.where(hi == m - 1, np.minimum(lo, m - 3), lo)
    # Local frame at each point: u along the window's chord (the travel direction).
    chord = xy[hi] - xy[lo]
    d = chord / np.linalg.norm(chord, axis=1, keepdims=True)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    a, b, c0 = np.empty(m), np.empty(m), np.empty(m)
    # Blocks of points whose windows together hold about _FIT_BLOCK entries: memory stays
    # linear in M whatever the window (a window of W points costs W entries per point).
    width = int(np.max(hi - lo)) + 1
    block = max(1, _FIT_BLOCK // width)
    for start in range(0, m, block):
        sl = slice(start, min(start + block, m))
        a[sl], b[sl], c0[sl] = _fit_circles(xy, sl, lo[sl], hi[sl], d[sl], n[sl])
    # Circle A(u^2 + w^2) + B u - w + D = 0: centre (-B/2A, 1/2A), tangent at the origin
    # along (1, B).  kappa = 1/R, positive when the centre lies left of the direction of
    # travel.  That is the window's chord direction (u) while the window turns through
    # less than about a radian.  A window that turns further (sparse points, or a wide
    # window on a tight curve) may turn by more than half a circle, and its chord can
    # then point backwards: the orientation of the triangle (first, middle, last point of
    # the window) gives the sense instead (points in counter-clockwise order on a circle
    # always form a counter-clockwise triangle, and a window turning that far makes the
    # triangle large compared with the noise).
    radicand = np.maximum(b * b + 1.0 - 4.0 * a * c0, 1e-300)
    kappa = 2.0 * a / np.sqrt(radicand)
    wide = (s[hi] - s[lo]) * np.abs(kappa) > 1.0
    mid = (lo + hi) // 2
    e1, e2 = xy[mid] - xy[lo], xy[hi] - xy[mid]
    turn = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    kappa = np.where(wide, np.abs(kappa) * np.where(turn < 0, -1.0, 1.0), kappa)

    # Project each point (the local origin) onto its circle: Newton steps along the gradient.
    pu, pw = np.zeros(m), np.zeros(m)
    for _ in range(4):
        f = a * (pu**2 + pw**2) + b * pu - pw + c0
        gu, gw = 2.0 * a * pu + b, 2.0 * a * pw - 1.0
        g2 = gu * gu + gw * gw
        pu, pw = pu - f * gu / g2, pw - f * gw / g2
    smoothed = xy + pu[:, None] * d + pw[:, None] * n
    return kappa, smoothed, d


_FIT_BLOCK = 1_000_000
"""Window entries fitted at once by :func:`_local_circles` (about 100 MB of work arrays)."""


def _fit_circles(xy: FloatArray, sl: slice, lo: np.ndarray, hi: np.ndarray, d: FloatArray,
                 n: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Least-squares circles ``w = A (u^2 + w^2) + B u + D`` (coefficients A, B, D) in the
    local frames ``(d, n)`` of the points ``xy[sl]``, each over its window ``lo..hi``."""
    width = int(np.max(hi - lo)) + 1
    m = len(xy)
    idx = lo[:, None] + np.arange(width)[None, :]
    mask = (idx <= hi[:, None]).astype(float)
    idx = np.minimum(idx, m - 1)
    rel = xy[idx] - xy[sl][:, None, :]
    u = np.einsum("mwk,mk->mw", rel, d)
    w = np.einsum("mwk,mk->mw", rel, n)
    # Scale each window to unit size so the normal equations stay well conditioned.
    ell = np.max(np.abs(u) * mask + np.abs(w) * mask, axis=1)
    ell = np.where(ell > 0, ell, 1.0)
    uh, wh = u / ell[:, None], w / ell[:, None]
    z = np.stack([uh**2 + wh**2, uh, np.ones_like(uh)], axis=-1) * mask[..., None]
    # Least squares by batched QR (normal equations would square the conditioning).
    q, r = np.linalg.qr(z)
    rhs = np.einsum("mwi,mw->mi", q, wh * mask)
    r = r + 1e-13 * np.eye(3)  # only bites for < 3 distinct points
    coef = np.linalg.solve(r, rhs[..., None])[..., 0]
    return coef[:, 0] / ell, coef[:, 1], coef[:, 2] * ell


def curvature(xy: ArrayLike, *, window: float = 0.0) -> FloatArray:
    """Signed curvature of raw path points by a local circle fit in arc length.

    Parameters
    ----------
    xy : array (M, 2)
        Path points [m] in travel order; spacing may be uneven.  Repeated points are
        given the curvature of the previous distinct point.
    window : float
        Half-width of the fitting window in arc length [m].  0 (default) uses the
        smallest window: the point, its neighbours and whatever lies within 1.5 median
        spacings (exact for circles and lines, fine for clean points).  For noisy
        points choose a wider window: the curvature's noise falls roughly like
        ``sigma / window^2``, while changes of curvature shorter than it are blurred.

    Returns
    -------
    array (M,)
        Signed curvature [1/m]; positive for left (counter-clockwise) turns.
    """
    a = as_points(xy)
    keep = distinct_mask(a)
    k = _local_circles(a[keep], float(window))[0]
    return k[np.cumsum(keep) - 1]


def smooth_points(xy: ArrayLike, window: float) -> FloatArray:
    """Project each point onto its local least-squares circle (see :func:`curvature`).

    A local-regression smoother: exact (no change) on circles and lines, noise reduced
    by averaging over ``window`` metres of arc length either side.  Projection removes
    most of the noise across the path, not along it; the residual (~ sigma / sqrt(n))
    would still make a spline through closely spaced points wiggle (its curvature
    error grows like residual / spacing^2), and noise larger than the spacing can even
    reverse the order of points.  So the result is thinned: a point is kept only when it
    lies at least ``window / 2`` ahead of the last kept one along the local direction of
    travel (the last point is always kept).
    """
    a = as_points(xy)
    a = a[distinct_mask(a)]
    if window <= 0.0:
        return a
    return _smooth(a, float(window))[0]


def _smooth(xy: FloatArray, window: float) -> tuple[FloatArray, np.ndarray]:
    """Project distinct points onto local circles, then thin to a spacing of at least
    window / 2; returns the points and the indices of the input points they come from.

    Points far denser than the window are first averaged in runs of ``g`` consecutive
    points spanning at most window / _POINTS_PER_WINDOW (a box filter much shorter than
    the window, so the fit barely changes) to keep the work per point bounded."""
    origin = np.arange(len(xy))
    if len(xy) > 3:
        g = int(window / (_POINTS_PER_WINDOW * float(np.median(np.diff(arc_length(xy))))))
        if g >= 2 and len(xy) // g >= 3:
            cut = len(xy) // g * g
            head = xy[:cut].reshape(-1, g, 2).mean(axis=1)
            xy = np.vstack([xy[:1], head[1:], xy[cut:] if cut < len(xy) else xy[-1:]])
            origin = np.concatenate([[0], np.arange(2 * g - 1, cut, g),
                                     np.arange(cut, len(origin)) if cut < len(origin)
                                     else [len(origin) - 1]])
            distinct = distinct_mask(xy)
            xy, origin = xy[distinct], origin[distinct]
    _, proj, d = _local_circles(xy, window)
    step = window / 2.0
    keep = [0]
    for j in range(1, len(proj)):
        if float(np.dot(proj[j] - proj[keep[-1]], d[j])) >= step:
            keep.append(j)
    if keep[-1] != len(proj) - 1:
        if len(keep) > 1 and float(np.dot(proj[-1] - proj[keep[-1]], d[-1])) < 0.5 * step:
            keep[-1] = len(proj) - 1  # end at the last point, not just short of it
        else:
            keep.append(len(proj) - 1)
    idx = np.asarray(keep)
    idx = idx[distinct_mask(proj[idx])]
    return proj[idx], origin[idx]


_POINTS_PER_WINDOW = 32
"""Fewest points per smoothing window [1] that :func:`_smooth` pre-averages down to."""


@dataclass(frozen=True)
class PathGeometry:
    """A smooth planar curve parametrised by arc length (plus optional headings along it).

    Built by :func:`fit_path`.  The curve is an interpolating cubic spline ``r(u)`` in
    chord length ``u``; ``_u_of_s`` maps arc length ``s`` to ``u`` (cubic Hermite with
    the exact slope du/ds = 1/|r'(u)|: linear interpolation left micrometre jitter in
    the positions, i.e. 1 % jitter in accelerations differenced at 10 ms).
    """

    spline: BSpline
    """Position spline r(u) -> [x, y] in {W} [m]."""
    length: float
    """Total arc length [m]."""
    _u_of_s: CubicHermiteSpline
    """Spline parameter u [m of chord length] as a function of arc length s [m]."""
    _s_table: FloatArray
    """Arc length at the table nodes [m]."""
    _phi_table: FloatArray
    """Unwrapped tangent angle at the table nodes [rad] (continuity reference)."""
    point_s: FloatArray
    """Arc length of each distinct fitted point along the curve [m], shape (M',)."""
    given_heading: PchipInterpolator | None = None
    """User headings as a function of u [rad] (unwrapped), or None."""

    def _u(self, s: ArrayLike) -> FloatArray:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.asarray(self._u_of_s(s), dtype=float)

    def position(self, s: ArrayLike) -> FloatArray:
        """Points at arc lengths ``s`` [m], shape (..., 2) in {W}."""
        return np.asarray(self.spline(self._u(s)), dtype=float)

    def tangent_angle(self, s: ArrayLike) -> FloatArray:
        """Direction of travel at ``s`` [rad], unwrapped continuously along the path."""
        d1 = np.asarray(self.spline(self._u(s), 1))
        raw = np.arctan2(d1[..., 1], d1[..., 0])
        ref = np.interp(np.asarray(s, dtype=float), self._s_table, self._phi_table)
        return ref + wrap_angle(raw - ref)

    def curvature(self, s: ArrayLike) -> FloatArray:
        """Signed curvature at ``s`` [1/m] from the spline's first and second derivatives."""
        u = self._u(s)
        d1 = np.asarray(self.spline(u, 1))
        d2 = np.asarray(self.spline(u, 2))
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        return cross / np.hypot(d1[..., 0], d1[..., 1]) ** 3

    def heading(self, s: ArrayLike) -> FloatArray:
        """User-given heading at ``s`` [rad] (continuous); needs ``given_heading``."""
        if self.given_heading is None:
            raise ValueError("this path has no user-given headings")
        return np.asarray(self.given_heading(self._u(s)), dtype=float)


def fit_path(
    xy: ArrayLike, headings: ArrayLike | None = None, *, smoothing: float = 0.0
) -> PathGeometry:
    """Fit the smooth curve a trajectory follows through path points.

    Parameters
    ----------
    xy : array (M, 2)
        Path points in {W} [m], in travel order, at least two distinct.
    headings : array (M,), optional
        A heading per point [rad], wrapped or not: consecutive headings are joined by
        the shorter rotation (unwrapped), so a turn of more than pi between two points
        needs points in between.  Interpolated with a shape-preserving cubic (PCHIP),
        which never overshoots the given headings: a planner's headings are
        collision-checked, a ringing spline's would not be.
    smoothing : float
        Window [m] of :func:`smooth_points` applied first (which thins the points to a
        spacing of window / 2; headings are kept at the points kept); 0 interpolates
        the points as given.

    Raises
    ------
    TrajectoryError
        Fewer than two distinct points, or non-finite values.
    """
    a = as_points(xy)
    th = None
    if headings is not None:
        th = np.asarray(headings, dtype=float).reshape(-1)
        if th.shape[0] != a.shape[0]:
            raise TrajectoryError(
                f"path: expected one heading per point ({a.shape[0]}), got {th.shape[0]}"
            )
        if not np.all(np.isfinite(th)):
            bad = int(np.argwhere(~np.isfinite(th))[0, 0])
            raise TrajectoryError(f"path: heading {bad} is not finite: {th[bad]}")
        th = np.unwrap(th)
    keep = distinct_mask(a)
    if int(np.sum(keep)) < 2:
        raise TrajectoryError(
            f"path: expected at least 2 distinct points, got {int(np.sum(keep))}"
        )
    pts = a[keep]
    point_heading = None if th is None else _run_end_headings(th, keep)
    if smoothing > 0.0:
        pts, kept = _smooth(pts, float(smoothing))
        if len(pts) < 2:
            raise TrajectoryError(
                f"path: smoothing over {smoothing} m leaves fewer than 2 points"
            )
        if point_heading is not None:
            point_heading = point_heading[kept]
    u = arc_length(pts)
    spline = _interpolating_spline(u, pts)
    # Arc length by Simpson integration of |r'(u)| on a fine grid (~1 mm or 8 per knot).
    n_fine = int(max(8 * len(u), u[-1] / 1e-3, 64))
    uf = np.linspace(0.0, u[-1], 2 * (min(n_fine, 400_000) // 2) + 1)
    d1 = spline(uf, 1)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    h = uf[1] - uf[0]
    seg = h / 3.0 * (speed[:-2:2] + 4.0 * speed[1:-1:2] + speed[2::2])
    s_nodes = np.concatenate([[0.0], np.cumsum(seg)])
    u_nodes = uf[::2]
    phi = np.unwrap(np.arctan2(d1[::2, 1], d1[::2, 0]))
    given = None
    if point_heading is not None:
        # A repeated point keeps the heading of its last occurrence (the pose it ends in);
        # smoothing keeps the headings of the points it keeps.
        given = PchipInterpolator(u, point_heading)
    return PathGeometry(
        spline=spline,
        length=float(s_nodes[-1]),
        _u_of_s=CubicHermiteSpline(s_nodes, u_nodes, 1.0 / np.maximum(speed[::2], 1e-12)),
        _s_table=s_nodes,
        _phi_table=phi,
        point_s=np.interp(u, u_nodes, s_nodes),
        given_heading=given,
    )


def _interpolating_spline(u: FloatArray, pts: FloatArray) -> BSpline:
    """Cubic through the points with Bessel end tangents (those of the parabola through
    the three end points).  SciPy's default not-a-knot ends can hook: through sparse
    waypoints with a short last segment they gave curvatures up to 4e4 m^-1 at the ends,
    where Bessel ends stay below 8 m^-1 (300 random waypoint sets, 0.3-2 m apart)."""
    if len(pts) < 4:
        return make_interp_spline(u, pts, k=len(pts) - 1, axis=0)
    d0 = make_interp_spline(u[:3], pts[:3], k=2, axis=0)(u[0], 1)
    d1 = make_interp_spline(u[-3:], pts[-3:], k=2, axis=0)(u[-1], 1)
    return make_interp_spline(u, pts, k=3, axis=0, bc_type=([(1, d0)], [(1, d1)]))


def _run_end_headings(th: FloatArray, keep: np.ndarray) -> FloatArray:
    """For each distinct point, the heading of the last repeat of that point."""
    group = np.cumsum(keep) - 1
    out = np.empty(int(group[-1]) + 1)
    out[group] = th  # later repeats overwrite earlier ones
    return out


def resample_uniform(geometry: PathGeometry, spacing: float) -> tuple[FloatArray, FloatArray]:
    """Points every ``spacing`` metres of arc length (the last one at the end).

    Returns
    -------
    s : array (K,)
        Arc lengths [m], uniform; the spacing is reduced (at most to ``spacing``) so
        that ``length`` is a whole number of steps.
    xy : array (K, 2)
        Points in {W} [m].
    """
    if not spacing > 0:
        raise TrajectoryError(f"spacing must be positive, got {spacing}")
    n = max(int(np.ceil(geometry.length / spacing - 1e-9)), 1)
    s = np.linspace(0.0, geometry.length, n + 1)
    return s, geometry.position(s)
