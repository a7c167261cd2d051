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

The path's first and last segments extend as rays, so a robot behind the start or
past the end gets a lateral error perpendicular to the path, not the distance to the
end point.

The nearest point is searched within ``window`` metres of arc length around the
time-indexed reference point, so that a path that crosses itself (figure-eight) or
comes back beside itself does not snap to the wrong pass; ``window=None`` searches
the whole path (for logs whose times do not match the reference's).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import TrajectoryError
from triswerve.geometry import wrap_angle
from triswerve.reference.trajectory import Trajectory
from triswerve.types import FloatArray

DEFAULT_WINDOW_M = 1.0
"""Default half-width of the nearest-point search window [m of arc length]."""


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
    """Arc length of the nearest path point along the polyline [m], shape (K,)."""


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


def _polyline(reference: Trajectory) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vertices (distinct consecutive positions), their headings, arc lengths, and for
    every reference sample the arc length of its position."""
    pts = np.asarray(reference.states[:, :2], dtype=float)
    th = np.asarray(reference.states[:, 2], dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])  # drop samples where the reference stands
    s_samples = np.concatenate([[0.0], np.cumsum(seg)])
    verts, vth, vs = pts[keep], th[keep], s_samples[keep]
    if len(verts) < 2:
        raise TrajectoryError(f"reference '{reference.name}': the path has zero length; "
                              "path errors need a moving reference")
    return verts, vth, vs, s_samples


def path_errors(t: ArrayLike, poses: ArrayLike, reference: Trajectory, *,
                window: float | None = DEFAULT_WINDOW_M) -> PathErrors:
    """Lateral, heading and along-track errors of ``poses`` against ``reference``.

    Parameters
    ----------
    t : array (K,)
        Sample times [s] on the reference's clock (t = 0 at its start).
    poses : array (K, 3)
        Poses [x, y, theta] in {W} [m, m, rad].
    reference : Trajectory
        The reference; its positions form the path polyline.
    window : float or None
        Half-width [m of arc length] of the nearest-point search around the
        time-indexed reference point; None = the whole path.

    Returns
    -------
    PathErrors
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if tt.shape[0] != p.shape[0]:
        raise ValueError(f"t has {tt.shape[0]} samples, poses {p.shape[0]}")
    verts, vth, vs, s_samples = _polyline(reference)
    a, d = verts[:-1], np.diff(verts, axis=0)          # segment starts, vectors (M, 2)
    l2 = np.sum(d * d, axis=1)
    s_a, s_b = vs[:-1], vs[1:]
    s_time = np.interp(tt, reference.t, s_samples)     # time-indexed reference arc length
    # The end segments extend as rays, so that a robot behind the start or past the end
    # gets its perpendicular (lateral) distance, not its distance to the end point.
    t_lo, t_hi = np.zeros(len(a)), np.ones(len(a))
    t_lo[0], t_hi[-1] = -np.inf, np.inf

    k, m = p.shape[0], a.shape[0]
    lateral = np.empty(k)
    heading_ref = np.empty(k)
    nearest = np.empty((k, 2))
    s_near = np.empty(k)
    chunk = 256 if window is not None else max(1, 2_000_000 // max(m, 1))
    for lo in range(0, k, chunk):
        hi = min(k, lo + chunk)
        # Candidate segments: all, or the contiguous range that any pose of this chunk's
        # window can reach (s_a, s_b are sorted), refined per pose below.
        j0, j1 = 0, m
        if window is not None:
            st = s_time[lo:hi]
            j0 = int(np.searchsorted(s_b, st.min() - window, side="left"))
            j1 = int(np.searchsorted(s_a, st.max() + window, side="right"))
            j0, j1 = min(j0, m - 1), max(j1, min(j0, m - 1) + 1)
        sa, dd, ll = a[j0:j1], d[j0:j1], l2[j0:j1]
        q = p[lo:hi, None, :2]                          # (c, 1, 2)
        rel = q - sa[None]                              # (c, M', 2)
        tau = np.clip(np.sum(rel * dd[None], axis=2) / ll[None], t_lo[None, j0:j1],
                      t_hi[None, j0:j1])
        proj = sa[None] + tau[..., None] * dd[None]
        dist2 = np.sum((q - proj) ** 2, axis=2)
        if window is not None:
            stc = s_time[lo:hi, None]
            outside = (s_b[None, j0:j1] < stc - window) | (s_a[None, j0:j1] > stc + window)
            # The segment holding the time-indexed point (np.interp clamps s_time to the
            # path) always overlaps the window, so every row keeps a finite candidate.
            dist2 = np.where(outside, np.inf, dist2)
        jl = np.argmin(dist2, axis=1)
        rows = np.arange(hi - lo)
        tj = tau[rows, jl]
        pj = proj[rows, jl]
        j = jl + j0
        off = p[lo:hi, :2] - pj
        cross = d[j, 0] * off[:, 1] - d[j, 1] * off[:, 0]
        lateral[lo:hi] = np.copysign(np.hypot(off[:, 0], off[:, 1]), cross)
        tc = np.clip(tj, 0.0, 1.0)
        heading_ref[lo:hi] = vth[:-1][j] + tc * (vth[1:][j] - vth[:-1][j])
        nearest[lo:hi] = pj
        s_near[lo:hi] = s_a[j] + tj * (s_b[j] - s_a[j])
    heading = wrap_angle(p[:, 2] - heading_ref)
    return PathErrors(lateral=lateral, heading=heading, along_track=s_near - s_time,
                      nearest=nearest, s_nearest=s_near)


def _rmse(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else 0.0


def _maxabs(x: FloatArray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def compute_metrics(t: ArrayLike, poses: ArrayLike, reference: Trajectory, *,
                    compute_us: ArrayLike | None = None, horizons: ArrayLike | None = None,
                    statuses: Sequence[str] | None = None,
                    window: float | None = DEFAULT_WINDOW_M) -> TrackingMetrics:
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
        Nearest-point search window, see :func:`path_errors`.
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    e = path_errors(tt, p, reference, window=window)
    ct = None if compute_us is None else np.asarray(compute_us, dtype=float)
    hz = None if horizons is None else np.asarray(horizons, dtype=float)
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


def metrics_from_log(log: Any, reference: Trajectory, *,
                     window: float | None = DEFAULT_WINDOW_M) -> TrackingMetrics:
    """:func:`compute_metrics` of a :class:`~triswerve.sim.runlog.RunLog` (ground truth)."""
    return compute_metrics(log.t, log.true_pose, reference, compute_us=log.compute_us,
                           horizons=log.horizon, statuses=log.status, window=window)


def summary_dict(metrics: TrackingMetrics, **meta: Any) -> dict[str, Any]:
    """A JSON-ready dict: ``meta`` (controller, plant, robot, ...) then every metric."""
    out: dict[str, Any] = dict(meta)
    out.update(asdict(metrics))
    return out
