"""Evaluating a recorded pose log against a reference with the simulation's metrics.

The paper's robot wrote its pose (from a laser rangefinder) to a text file; users have
such logs.  :func:`evaluate_log` computes exactly the metrics of a simulated run
(:mod:`triswerve.analysis.metrics`) on the log's own samples, so evaluating a triswerve
run's ``log.csv`` reproduces that run's summary.

Clock: the log's first sample is taken as the reference's t = 0 unless ``time_offset``
says otherwise (log time + offset = reference time).  The log may be sampled at another
rate than the reference: lateral and heading errors use the path only, with the
nearest point found by the continuous search of :mod:`triswerve.analysis.metrics`
(it follows the robot along the path, so a log that starts late, lags or runs on an
offset clock gets the right lateral error); the along-track error interpolates the
time-indexed reference at the log's times, so a clock offset shows there (a log that
starts 2 s late reads 2 s worth of arc length ahead).

A log that cannot be matched to the reference is refused with a :class:`LogError`
naming the file: no sample within the reference's time span (after the offset), or
more than half of its poses (:data:`MATCH_FRACTION`) farther than
:data:`MATCH_DISTANCE_M` from every point of the reference path between its ends (a
wrong reference, frame or unit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from triswerve.analysis.metrics import (
    DEFAULT_WINDOW_M,
    PathErrors,
    TrackingMetrics,
    compute_metrics,
    distance_to_path,
    path_errors,
)
from triswerve.analysis.pose_log import PoseLog
from triswerve.errors import LogError
from triswerve.reference.trajectory import Trajectory
from triswerve.types import FloatArray, JsonObject

MATCH_DISTANCE_M = 1.0
"""A pose farther than this from every point of the reference path [m] is unmatched."""

MATCH_FRACTION = 0.5
"""A log with more than this fraction of unmatched poses is refused."""


@dataclass(frozen=True)
class EvaluatedLog:
    """A pose log on the reference's clock: a
    :class:`~triswerve.analysis.history.CurvatureHistory`, what the tracking figure reads."""

    t: FloatArray
    """Sample times on the reference's clock [s], shape (K,)."""
    true_pose: FloatArray
    """Logged poses [x, y, theta] (the log is the ground truth), shape (K, 3)."""
    meas_pose: FloatArray
    """Same as ``true_pose``: a log has one pose source."""
    kappa_ref: FloatArray
    """Reference curvature at the log's times [1/m], shape (K,)."""
    horizon: None = None
    """A recorded log carries no MPC horizon."""


@dataclass(frozen=True)
class Evaluation:
    """Metrics of a pose log and what had to be done to the log to get them."""

    metrics: TrackingMetrics
    """The same metrics a simulated run reports."""
    log: EvaluatedLog
    """The log on the reference's clock (for figures)."""
    time_offset_s: float
    """Added to the log's times to put them on the reference's clock [s]."""
    samples_outside_reference: int
    """Log samples before the reference's start or after its end (kept: the path's end
    segments extend as rays, and the along-track error is against the clamped end)."""

    def report(self, pose_log: PoseLog) -> JsonObject:
        """JSON-ready facts about the log for ``summary.json``."""
        return {
            "log": pose_log.source,
            "log_samples": len(pose_log.t),
            "log_median_dt_s": pose_log.median_dt,
            "log_duplicates_dropped": pose_log.duplicates_dropped,
            "log_reordered": pose_log.reordered,
            "log_gaps": [list(g) for g in pose_log.gaps],
            "log_gap_time_s": float(sum(b - a for a, b in pose_log.gaps)),
            "time_offset_s": self.time_offset_s,
            "samples_outside_reference": self.samples_outside_reference,
        }


def evaluate_log(
    pose_log: PoseLog,
    reference: Trajectory,
    *,
    time_offset: float | None = None,
    window: float | None = DEFAULT_WINDOW_M,
) -> Evaluation:
    """Metrics of ``pose_log`` against ``reference``.

    Parameters
    ----------
    pose_log : PoseLog
        A checked log (:func:`triswerve.analysis.pose_log.load_pose_log`).
    reference : Trajectory
        What the robot was asked to follow.
    time_offset : float, optional
        Log time + offset = reference time [s]; default: minus the log's first time.
    window : float or None
        Nearest-point search, see :func:`~triswerve.analysis.metrics.path_errors`:
        None (default) = the continuous search, right for any clock offset; a number
        [m] = the old search within that much arc length of the time-indexed point;
        ``math.inf`` = the whole path per sample, without continuity.

    Raises
    ------
    LogError
        When no sample falls within the reference's time span, or more than
        :data:`MATCH_FRACTION` of the poses are farther than :data:`MATCH_DISTANCE_M`
        from the whole reference path.
    """
    offset = -float(pose_log.t[0]) if time_offset is None else float(time_offset)
    if not np.isfinite(offset):
        raise LogError(f"time offset: expected a finite number of seconds, got {time_offset}")
    t = pose_log.t + offset
    outside = int(np.count_nonzero((t < reference.t[0] - 1e-9) | (t > reference.t[-1] + 1e-9)))
    if outside == len(t):
        raise LogError(
            f"{pose_log.source}: no sample falls within the reference's "
            f"{reference.duration:g} s after applying a time offset of {offset:g} s"
        )
    errors = path_errors(t, pose_log.poses, reference, window=window)
    _check_matches(pose_log, reference, errors)
    metrics = compute_metrics(t, pose_log.poses, reference, errors=errors)
    ev_log = EvaluatedLog(
        t=t,
        true_pose=pose_log.poses,
        meas_pose=pose_log.poses,
        kappa_ref=np.interp(t, reference.t, reference.kappa),
    )
    return Evaluation(
        metrics=metrics, log=ev_log, time_offset_s=offset, samples_outside_reference=outside
    )


def _check_matches(pose_log: PoseLog, reference: Trajectory, errors: PathErrors) -> None:
    """Refuse a log most of whose poses are far from the whole reference path."""
    k = len(errors.lateral)
    # A pose whose nearest point lies on the path (not on an end ray) within the
    # threshold is matched; only the others need the whole-path search.
    s_end = float(np.sum(np.hypot(*np.diff(reference.states[:, :2], axis=0).T)))
    on_path = (errors.s_nearest >= 0.0) & (errors.s_nearest <= s_end)
    cand = np.flatnonzero(~(on_path & (np.abs(errors.lateral) <= MATCH_DISTANCE_M)))
    if cand.size <= MATCH_FRACTION * k:
        return
    dist = distance_to_path(pose_log.poses[cand, :2], reference)
    far = dist > MATCH_DISTANCE_M
    n_far = int(np.count_nonzero(far))
    if n_far > MATCH_FRACTION * k:
        raise LogError(
            f"{pose_log.source}: {n_far} of {k} poses are more than {MATCH_DISTANCE_M:g} m "
            f"from the path of reference '{reference.name}' (median {np.median(dist[far]):.3g}"
            " m); the log does not match this reference (check the reference, and the log's "
            "frame and units)"
        )
