"""Tracking metrics (SPEC §6): path errors of a pose sequence against a reference.

They take plain arrays (times, poses) so that they work on a simulated run's ground
truth and on a pose log recorded on a real robot alike.

Definitions
-----------
- **Lateral error** [m]: signed distance from the robot's centre to the reference
  *path* — the polyline through the reference positions, projecting onto segments,
  not just the nearest sample.  Positive when the robot is left of the path (seen
  along the direction of travel).
- **Heading error** [rad, reported in deg]: theta minus the reference heading at that
  nearest path point (interpolated along the segment), wrapped to (-pi, pi].
- **Along-track error** [m]: arc length of the nearest path point minus the arc
  length of the *time-indexed* reference point at the same time; positive = ahead.
  A robot that lags the reference by 3 m has a lateral error of ~0 and an along-track
  error of -3 m: lag is never mistaken for lateral error.

The path's first and last segments extend as rays, so a robot behind the start or
past the end gets a lateral error perpendicular to the path, not the distance to the
end point.

How the nearest point is found (``window=None``, the default)
-------------------------------------------------------------
The search follows the robot along the path instead of trusting the clock, so that
lag, a late-starting log or a clock offset do not matter, while a path that crosses
itself (figure-eight) or comes back beside itself keeps the pass the robot is on:

1. **First sample.**  Every pass of the path near the pose is a candidate: the runs
   of consecutive segments within :data:`RELOCATE_M` of the nearest distance, each
   with its own nearest point.  The clock picks the one nearest in arc length to the
   time-indexed reference point, unless the pose's heading agrees with another
   candidate's reference heading better by more than :data:`HEADING_TIE_RAD`; then
   the heading picks.  Where only one pass is near (most of any path), that is the
   global nearest point, wherever the clock says the robot should be; a run of a
   figure-eight that starts at its crossing starts on the first pass, even with an
   initial offset, and a log that starts late at the crossing on the second pass
   starts there (its heading says so).
2. **Each later sample** searches around the previous sample's nearest arc length,
   within the arc length the robot can physically cover in that step:
   ``SPEED_FACTOR * max(v_ref_max, v_obs) * dt + STEP_MARGIN_M``, where ``v_ref_max``
   is the reference's top speed, ``v_obs`` the :data:`SPEED_QUANTILE` quantile of the
   pose's own per-step speeds (so a fast robot widens it, a stray pose does not) and
   ``dt`` the time step (so a log gap widens it).  The window doubles while its best
   point lies on its edge (the robot outran the budget, e.g. far inside a tight bend,
   where the nearest point moves faster than the robot).
3. **Relocation.**  Where the local best is farther than :data:`RELOCATE_M` from the
   robot and the whole path's nearest point is closer than it by more than
   :data:`RELOCATE_M`, the search jumps — to the pass near the robot chosen as for
   the first sample, with the previous point in place of the clock — provided the
   jump is plausible: the next sample's pass nearest to the new point lies within
   that sample's step budget of it (a single stray pose does not move the search).
   So the search recovers from a wrong start or a jump of the pose source, and a
   robot tracking its own pass with less than :data:`RELOCATE_M` of error is never
   moved to the other pass at a crossing.

Positions that are genuinely ambiguous stay so: a pose that jumps along the path by
far more than the budget (a teleport, or a log gap longer than a lap) and lands next
to a crossing may be matched to the pass nearer in arc length.

The work is chunked: runs of samples are searched together against the few segments
their budgets can reach, and the result is the one the sample-by-sample rule gives
(a chunk is cut where it would differ); the whole-path search is only made for
samples farther than :data:`RELOCATE_M` from their local best.  Memory stays bounded:
at most :data:`_MAX_ELEMENTS` pose-segment pairs at a time, plus a few arrays the
length of the path for the first sample and each relocation.

Other searches: ``window=w`` (a number [m]) is the earlier *time-windowed* search —
the nearest point within ``w`` of arc length around the time-indexed reference point,
per sample, with no continuity.  It is right only while the robot stays within ``w``
of the reference along the path (lag > ``w`` shows up as lateral error).
``window=math.inf`` is a pure whole-path search, which snaps to the wrong pass at a
crossing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from triswerve.analysis.history import PoseHistory, SolverHistory
from triswerve.errors import ConfigError, LogError, TrajectoryError
from triswerve.geometry import wrap_angle
from triswerve.reference.trajectory import Trajectory
from triswerve.types import FloatArray, JsonObject, JsonValue

IntArray = NDArray[np.intp]

DEFAULT_WINDOW_M: float | None = None
"""Default ``window`` of the nearest-point search: None = the continuous search (see the
module docstring); a number [m] selects the old time-windowed search."""

SPEED_FACTOR = 3.0
"""Safety factor on the distance the robot can cover in one step (the nearest point
moves faster than the robot inside a bend: by 1 / (1 - kappa d))."""

STEP_MARGIN_M = 0.01
"""Added to every step's search budget [m]."""

SPEED_QUANTILE = 0.95
"""The observed pose speed in the search budget is this quantile of the per-step speeds
(a stray pose, two fast steps, does not widen every window)."""

RELOCATE_M = 0.25
"""The search jumps to the whole path's nearest point only when that is closer than the
local best by more than this [m] (and the jump is plausible, see the module docstring)."""

HEADING_TIE_RAD = math.pi / 6
"""First sample: between two about equally near candidates, the heading decides when
the pose's heading agrees with one better by more than this [rad]."""

_MAX_ELEMENTS = 250_000
"""Pose-segment pairs evaluated at once (bounds the temporary arrays to a few MB)."""

_CHUNK_ROWS = 256
_CHUNK_BUDGET_M = 1.0
"""A chunk of samples searched together spans at most this many rows, and its windows at
most this much arc length either side of the anchor [m]."""


@dataclass(frozen=True)
class PathErrors:
    """Per-sample errors of a pose sequence against a reference path."""

    lateral: FloatArray
    """Signed distance to the path [m], left positive, shape (K,)."""
    heading: FloatArray
    """theta - reference heading at the nearest path point [rad], wrapped, shape (K,)."""
    along_track: FloatArray
    """Arc length of the nearest point - that of the time-indexed reference [m], (K,)."""
    nearest: FloatArray
    """Nearest path point [x, y] in {W} [m], shape (K, 2); the first and last segments
    extend as rays beyond the path's ends."""
    s_nearest: FloatArray
    """Arc length of the nearest path point along the polyline [m], shape (K,); below 0
    or beyond the path's length on the end rays."""


@dataclass(frozen=True)
class TrackingMetrics:
    """Summary numbers of one run (SPEC §6; the paper's Table 2 reports the first four)."""

    steps: int
    """Number of samples evaluated."""
    duration_s: float
    """Time span of the samples [s]."""
    lateral_error_max_m: float
    """max |lateral error| [m]."""
    lateral_error_rmse_m: float
    """RMS lateral error [m]."""
    heading_error_max_deg: float
    """max |heading error| [deg]."""
    heading_error_rmse_deg: float
    """RMS heading error [deg]."""
    along_track_error_max_m: float
    """max |along-track error| [m]."""
    along_track_error_rmse_m: float
    """RMS along-track error [m]."""
    final_position_error_m: float
    """Distance from the last pose to the reference's last position [m]."""
    solve_time_median_us: float | None
    """Median controller compute time per step [µs]; None without timings."""
    solve_time_p99_us: float | None
    """99th percentile of the compute time [µs] (linear interpolation)."""
    solve_time_max_us: float | None
    """Largest compute time [µs]."""
    horizon_min: int | None
    """Smallest prediction horizon used [steps]; None without horizons."""
    horizon_mean: float | None
    """Mean prediction horizon [steps]."""
    horizon_max: int | None
    """Largest prediction horizon used [steps]."""
    solver_failures: int
    """Steps whose solver status was not ``optimal`` (a fallback was applied)."""


class _Path:
    """The reference polyline as segments, with the end segments extended as rays."""

    def __init__(self, reference: Trajectory, *, rays: bool = True) -> None:
        pts = np.asarray(reference.states[:, :2], dtype=float)
        th = np.asarray(reference.states[:, 2], dtype=float)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        keep = np.concatenate([[True], seg > 1e-12])  # drop samples where the reference stands
        s_samples = np.concatenate([[0.0], np.cumsum(seg)])
        verts, vs = pts[keep], s_samples[keep]
        if len(verts) < 2:
            raise TrajectoryError(f"reference '{reference.name}': the path has zero length; "
                                  "path errors need a moving reference")
        self.s_samples = s_samples
        """Arc length of every reference sample's position [m]."""
        self.vth = th[keep]
        self.a = verts[:-1]                     # segment starts (M, 2)
        self.d = np.diff(verts, axis=0)         # segment vectors (M, 2)
        self.l2 = np.sum(self.d * self.d, axis=1)
        self.ax, self.ay = self.a[:, 0].copy(), self.a[:, 1].copy()
        self.dx, self.dy = self.d[:, 0].copy(), self.d[:, 1].copy()
        self.s_a, self.s_b = vs[:-1], vs[1:]
        self.m = len(self.a)
        # Arc-length extent of each segment, the end rays unbounded (sorted, for
        # searchsorted): segment j overlaps a window [lo, hi] iff s_hi[j] >= lo and
        # s_lo[j] <= hi.
        self.s_lo, self.s_hi = self.s_a.copy(), self.s_b.copy()
        self.s_lo[0], self.s_hi[-1] = -np.inf, np.inf
        self.t_lo, self.t_hi = np.zeros(self.m), np.ones(self.m)
        if rays:
            self.t_lo[0], self.t_hi[-1] = -np.inf, np.inf
        dt = np.diff(np.asarray(reference.t, dtype=float))
        moving = dt > 0
        self.v_max = float(np.max(seg[moving] / dt[moving])) if moving.any() else 0.0
        """The reference's top speed [m/s]."""

    def s_of(self, j: IntArray, tau: FloatArray) -> FloatArray:
        return self.s_a[j] + tau * (self.s_b[j] - self.s_a[j])

    def covers_all(self, lo: float, hi: float) -> bool:
        """Whether every segment overlaps [lo, hi]."""
        return bool(lo <= self.s_hi[0] and hi >= self.s_lo[-1])

    def nearest(self, q: FloatArray, lo: FloatArray,
                hi: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
        """Per point q[i], the nearest point on the segments overlapping [lo[i], hi[i]]
        (arc length): its segment, segment parameter and squared distance."""
        c = len(q)
        jj, tt, dd2 = np.empty(c, dtype=np.intp), np.empty(c), np.empty(c)
        j0s = np.searchsorted(self.s_hi, lo, side="left")
        j1s = np.searchsorted(self.s_lo, hi, side="right")
        i = 0
        while i < c:
            # Grow the block of rows while rows x (union of their segment ranges) fits.
            look = min(c, i + 4096)
            u0 = np.minimum.accumulate(j0s[i:look])
            u1 = np.maximum.accumulate(j1s[i:look])
            cost = np.arange(1, look - i + 1) * (u1 - u0)
            e = i + max(1, int(np.searchsorted(cost, _MAX_ELEMENTS, side="right")))
            j0, j1 = int(u0[e - i - 1]), int(u1[e - i - 1])
            if e - i == 1 and j1 - j0 > _MAX_ELEMENTS:     # one row, a huge path: split
                jj[i], tt[i], dd2[i] = self._nearest_one(q[i], int(j0s[i]), int(j1s[i]))
                i = e
                continue
            dx, dy = self.dx[None, j0:j1], self.dy[None, j0:j1]
            rx = q[i:e, 0, None] - self.ax[None, j0:j1]                # (b, M')
            ry = q[i:e, 1, None] - self.ay[None, j0:j1]
            tau = np.clip((rx * dx + ry * dy) / self.l2[None, j0:j1],
                          self.t_lo[None, j0:j1], self.t_hi[None, j0:j1])
            rx -= tau * dx
            ry -= tau * dy
            dist2 = rx * rx + ry * ry
            cols = np.arange(j0, j1)[None]
            outside = (cols < j0s[i:e, None]) | (cols >= j1s[i:e, None])
            dist2 = np.where(outside, np.inf, dist2)  # every row keeps >= 1 segment
            jl = np.argmin(dist2, axis=1)
            rows = np.arange(e - i)
            jj[i:e], tt[i:e], dd2[i:e] = jl + j0, tau[rows, jl], dist2[rows, jl]
            i = e
        return jj, tt, dd2

    def _nearest_one(self, q: FloatArray, j0: int, j1: int) -> tuple[int, float, float]:
        tau, d2 = self.to_segments(q, j0, j1)
        k = int(np.argmin(d2))
        return j0 + k, float(tau[k]), float(d2[k])

    def to_segments(self, q: FloatArray, j0: int = 0,
                    j1: int | None = None) -> tuple[FloatArray, FloatArray]:
        """Segment parameter and squared distance of the point q's projection onto
        every segment j0 <= j < j1 (default: all), shape (j1 - j0,) each."""
        j1 = self.m if j1 is None else j1
        tau, d2 = np.empty(j1 - j0), np.empty(j1 - j0)
        for lo in range(j0, j1, _MAX_ELEMENTS):
            hi = min(j1, lo + _MAX_ELEMENTS)
            rx, ry = q[0] - self.ax[lo:hi], q[1] - self.ay[lo:hi]
            dx, dy = self.dx[lo:hi], self.dy[lo:hi]
            t = np.clip((rx * dx + ry * dy) / self.l2[lo:hi], self.t_lo[lo:hi],
                        self.t_hi[lo:hi])
            rx, ry = rx - t * dx, ry - t * dy
            tau[lo - j0:hi - j0], d2[lo - j0:hi - j0] = t, rx * rx + ry * ry
        return tau, d2

    def heading_at(self, j: IntArray, tau: FloatArray) -> FloatArray:
        tc = np.clip(tau, 0.0, 1.0)
        return self.vth[:-1][j] + tc * (self.vth[1:][j] - self.vth[:-1][j])


class _Global:
    """Squared distances from the poses to the whole path, computed on demand and kept."""

    def __init__(self, path: _Path, q: FloatArray) -> None:
        self.path, self.q = path, q
        self.done = np.zeros(len(q), dtype=bool)
        self.d2 = np.zeros(len(q))

    def ensure(self, rows: IntArray) -> None:
        rows = rows[~self.done[rows]]
        if rows.size:
            inf = np.full(rows.size, np.inf)
            self.d2[rows] = self.path.nearest(self.q[rows], -inf, inf)[2]
            self.done[rows] = True


def _continuous(path: _Path, q: FloatArray, theta: FloatArray, tt: FloatArray,
                s_time: FloatArray) -> tuple[IntArray, FloatArray]:
    """The continuous nearest-point search of the module docstring (all inputs finite)."""
    f = _Follower(path, q, theta, tt)
    f.out_j[0], f.out_tau[0], anchor = f.lock(0, float(s_time[0]))
    i = 1
    while i < f.n:
        i, anchor = f.chunk(i, anchor)
    return f.out_j, f.out_tau


class _Follower:
    """The state of the continuous search: each sample's step budget, the results so
    far, and the whole-path distances computed on demand."""

    def __init__(self, path: _Path, q: FloatArray, theta: FloatArray, tt: FloatArray
                 ) -> None:
        self.path, self.q, self.theta = path, q, theta
        self.n = n = len(q)
        dt = np.abs(np.diff(tt))
        moved = np.hypot(*np.diff(q, axis=0).T)
        speed = moved[dt > 0] / dt[dt > 0]
        # A stray pose makes two fast steps: a high quantile, not the maximum, of the
        # observed speed, so that it widens no window.
        v_obs = float(np.quantile(speed, SPEED_QUANTILE)) if speed.size else 0.0
        self.budget = np.zeros(n)
        """budget[i]: how far sample i's nearest point may be from i - 1's [m]."""
        self.budget[1:] = SPEED_FACTOR * max(path.v_max, v_obs) * dt + STEP_MARGIN_M
        self.out_j, self.out_tau = np.empty(n, dtype=np.intp), np.empty(n)
        self.glob = _Global(path, q)

    def lock(self, i: int, hint: float) -> tuple[int, float, float]:
        """Every pass of the path near pose i is a candidate (a run of consecutive
        segments within RELOCATE_M of the nearest distance, with its own nearest
        point); the one nearest in arc length to ``hint`` wins, unless the pose's
        heading agrees with another's reference heading better by HEADING_TIE_RAD."""
        path = self.path
        tau, d2 = path.to_segments(self.q[i])
        near = np.flatnonzero(np.sqrt(d2) <= math.sqrt(float(np.min(d2))) + RELOCATE_M)
        run = np.concatenate([[0], np.cumsum(np.diff(near) > 1)])   # pass id per segment
        order = np.lexsort((d2[near], run))
        starts = np.flatnonzero(np.concatenate([[True], np.diff(run[order]) > 0]))
        cj = near[order[starts]]                                     # best segment per pass
        ct = tau[cj]
        cs = path.s_of(cj, ct)
        herr = np.abs(wrap_angle(self.theta[i] - path.heading_at(cj, ct)))
        pick = int(np.argmin(np.abs(cs - hint)))
        best_h = int(np.argmin(herr))
        if herr[pick] - herr[best_h] > HEADING_TIE_RAD:
            pick = best_h
        return int(cj[pick]), float(ct[pick]), float(cs[pick])

    def one(self, i: int, anchor: float) -> float:
        """Sample i alone, from the previous sample's arc length ``anchor``: the window
        grows while its best point is on its edge; a far best point may relocate."""
        path, budget = self.path, self.budget
        b = float(budget[i])
        while True:
            lo, hi = anchor - b, anchor + b
            j_, tau_, d2_ = path.nearest(self.q[i:i + 1], np.array([lo]), np.array([hi]))
            j, tau, d2 = int(j_[0]), float(tau_[0]), float(d2_[0])
            s = float(path.s_of(j_, tau_)[0])
            if lo <= s <= hi or path.covers_all(lo, hi):
                break
            b *= 2.0  # the best point lies on the window's edge: follow the robot
        if math.sqrt(d2) > RELOCATE_M:
            self.glob.ensure(np.array([i]))
            if math.sqrt(d2) - math.sqrt(self.glob.d2[i]) > RELOCATE_M:
                # Jump, if the next sample confirms it: its own pass nearest to the new
                # point lies within its step budget.
                jl, tl, sl = self.lock(i, anchor)
                if i + 1 >= self.n or abs(self.lock(i + 1, sl)[2] - sl) <= budget[i + 1]:
                    j, tau, s = jl, tl, sl
        self.out_j[i], self.out_tau[i] = j, tau
        return s

    def chunk(self, i: int, anchor: float) -> tuple[int, float]:
        """Samples i, i + 1, ... searched together as far as that gives what the
        sample-by-sample rule gives, then the first one where it would not alone;
        returns the next sample and its anchor."""
        path, budget, glob = self.path, self.budget, self.glob
        cb = np.cumsum(budget[i:i + _CHUNK_ROWS])
        e = max(1, int(np.searchsorted(cb, _CHUNK_BUDGET_M, side="right")))
        cum = cb[:e]
        # Search each row of the chunk over everything it could reach from the anchor;
        # where the result lies within the row's own budget of the previous row's (and
        # needs no relocation), it is exactly what the sample-by-sample rule gives.
        j, tau, d2 = path.nearest(self.q[i:i + e], anchor - cum, anchor + cum)
        s = path.s_of(j, tau)
        prev = np.concatenate([[anchor], s[:-1]])
        ok = np.abs(s - prev) <= budget[i:i + e]
        n_ok = e if bool(ok.all()) else int(np.argmin(ok))
        d = np.sqrt(d2[:n_ok])
        far = np.flatnonzero(d > RELOCATE_M)
        if far.size:
            glob.ensure(i + far)
            jump = d[far] - np.sqrt(glob.d2[i + far]) > RELOCATE_M
            if jump.any():
                n_ok = int(far[np.argmax(jump)])
        self.out_j[i:i + n_ok], self.out_tau[i:i + n_ok] = j[:n_ok], tau[:n_ok]
        if n_ok:
            anchor = float(s[n_ok - 1])
        i += n_ok
        if n_ok < e:
            anchor = self.one(i, anchor)
            i += 1
        return i, anchor


def path_errors(t: ArrayLike, poses: ArrayLike, reference: Trajectory, *,
                window: float | None = DEFAULT_WINDOW_M) -> PathErrors:
    """Lateral, heading and along-track errors of ``poses`` against ``reference``.

    Parameters
    ----------
    t : array (K,)
        Sample times [s] on the reference's clock (t = 0 at its start), in order.
    poses : array (K, 3)
        Poses [x, y, theta] in {W} [m, m, rad], in time order.  Samples with a
        non-finite value get NaN errors and are skipped by the search.
    reference : Trajectory
        The reference; its positions form the path polyline.
    window : float or None
        None (default): the continuous search of the module docstring, which follows
        the robot along the path (immune to lag and clock offsets, keeps the pass at
        a crossing).  A positive number [m]: the nearest point within that much arc
        length of the time-indexed reference point, per sample (the earlier
        behaviour; lag beyond it reads as lateral error); ``math.inf``: the whole path
        per sample, without continuity.

    Returns
    -------
    PathErrors
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if tt.shape[0] != p.shape[0]:
        raise LogError(f"t has {tt.shape[0]} samples, poses {p.shape[0]}")
    if window is not None and not window > 0:
        raise ConfigError(f"window: expected a positive number of metres or None, got {window}")
    path = _Path(reference)
    s_time = np.interp(tt, reference.t, path.s_samples)  # time-indexed reference arc length
    k = p.shape[0]
    valid = np.all(np.isfinite(p), axis=1) & np.isfinite(tt)
    lateral, heading = np.full(k, np.nan), np.full(k, np.nan)
    nearest, s_near = np.full((k, 2), np.nan), np.full(k, np.nan)
    if valid.any():
        q, th, tv, sv = p[valid, :2], p[valid, 2], tt[valid], s_time[valid]
        if window is None:
            j, tau = _continuous(path, q, th, tv, sv)
        else:
            j, tau, _ = path.nearest(q, sv - window, sv + window)
        pj = path.a[j] + tau[:, None] * path.d[j]
        off = q - pj
        cross = path.d[j, 0] * off[:, 1] - path.d[j, 1] * off[:, 0]
        lateral[valid] = np.copysign(np.hypot(off[:, 0], off[:, 1]), cross)
        heading[valid] = wrap_angle(th - path.heading_at(j, tau))
        nearest[valid] = pj
        s_near[valid] = path.s_of(j, tau)
    return PathErrors(lateral=lateral, heading=heading, along_track=s_near - s_time,
                      nearest=nearest, s_nearest=s_near)


def distance_to_path(points: ArrayLike, reference: Trajectory) -> FloatArray:
    """Distance [m] from each point [x, y] (shape (K, 2)) to the nearest point of the
    whole reference polyline, between its ends (no rays), shape (K,)."""
    q = np.asarray(points, dtype=float).reshape(-1, 2)
    path = _Path(reference, rays=False)
    inf = np.full(len(q), np.inf)
    _, _, d2 = path.nearest(q, -inf, inf)
    return np.sqrt(d2)


def _rmse(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else 0.0


def _maxabs(x: FloatArray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def compute_metrics(t: ArrayLike, poses: ArrayLike, reference: Trajectory, *,
                    compute_us: ArrayLike | None = None, horizons: ArrayLike | None = None,
                    statuses: Sequence[str] | None = None,
                    window: float | None = DEFAULT_WINDOW_M,
                    errors: PathErrors | None = None) -> TrackingMetrics:
    """Summary metrics of a pose sequence against ``reference`` (see module docstring).

    Parameters
    ----------
    t, poses
        Sample times [s] (K,) and poses [x, y, theta] (K, 3) — ground truth for a
        simulated run, the recorded log for a real one.
    reference : Trajectory
        What was tracked.
    compute_us : array (K,), optional
        Controller compute time per step [µs].
    horizons : array (K,), optional
        Prediction horizon Np per step [steps].
    statuses : sequence of str, optional
        Solver status per step; anything but ``optimal`` counts as a failure.
    window : float or None
        Nearest-point search, see :func:`path_errors`.
    errors : PathErrors, optional
        :func:`path_errors` of these very ``t``, ``poses`` and ``reference``, when the
        caller has them already (``window`` is then not used).
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if errors is None:
        e = path_errors(tt, p, reference, window=window)
    elif errors.lateral.shape != tt.shape:
        raise LogError(f"errors has {errors.lateral.shape[0]} samples, t {tt.shape[0]}")
    else:
        e = errors
    ct = None if compute_us is None else np.asarray(compute_us, dtype=float)
    hz = None if horizons is None else np.asarray(horizons, dtype=float)
    if hz is not None:
        hz = hz[hz > 0]  # 0: a step (or a tracker) without a prediction horizon
    final = float(np.hypot(*(p[-1, :2] - reference.states[-1, :2]))) if len(p) else math.nan
    return TrackingMetrics(
        steps=int(tt.shape[0]),
        duration_s=float(tt[-1] - tt[0]) if tt.size else 0.0,
        lateral_error_max_m=_maxabs(e.lateral),
        lateral_error_rmse_m=_rmse(e.lateral),
        heading_error_max_deg=math.degrees(_maxabs(e.heading)),
        heading_error_rmse_deg=math.degrees(_rmse(e.heading)),
        along_track_error_max_m=_maxabs(e.along_track),
        along_track_error_rmse_m=_rmse(e.along_track),
        final_position_error_m=final,
        solve_time_median_us=None if ct is None or not ct.size else float(np.median(ct)),
        solve_time_p99_us=None if ct is None or not ct.size else float(np.percentile(ct, 99)),
        solve_time_max_us=None if ct is None or not ct.size else float(np.max(ct)),
        horizon_min=None if hz is None or not hz.size else int(np.min(hz)),
        horizon_mean=None if hz is None or not hz.size else float(np.mean(hz)),
        horizon_max=None if hz is None or not hz.size else int(np.max(hz)),
        solver_failures=0 if statuses is None else sum(1 for s in statuses if s != "optimal"),
    )


def metrics_from_log(log: PoseHistory, reference: Trajectory, *,
                     window: float | None = DEFAULT_WINDOW_M) -> TrackingMetrics:
    """:func:`compute_metrics` of a run's record on its true poses.

    ``log`` is any :class:`~triswerve.analysis.history.PoseHistory`: a
    :class:`~triswerve.sim.runlog.RunLog`, an evaluated pose log, a reproduction trace.
    The horizons are summarised where it has them, the compute times and solver
    failures where it is a :class:`~triswerve.analysis.history.SolverHistory` (a
    simulated run); otherwise those metrics are None and 0.
    """
    compute_us, statuses = None, None
    if isinstance(log, SolverHistory):
        compute_us, statuses = log.compute_us, log.status
    return compute_metrics(log.t, log.true_pose, reference, compute_us=compute_us,
                           horizons=log.horizon, statuses=statuses, window=window)


def summary_dict(metrics: TrackingMetrics, **meta: JsonValue) -> JsonObject:
    """A JSON-ready dict: ``meta`` (controller, plant, robot, ...) then every metric."""
    out: JsonObject = dict(meta)
    out.update(asdict(metrics))
    return out
