"""Compute time per step, measured in a dedicated serial pass in the main process.

Times measured inside parallel workers include the other workers' load, so the
compute columns of Table 2 and of the trade-off come from here instead.  After the
parallel sweeps, each run's controller is *replayed* here: a fresh tracker is reset
and fed, step by step, the very poses the run gave its tracker.  The tracker is
deterministic, so the replay repeats the run's computations exactly (same QPs, same
active sets, same commands — :func:`replay_timing` checks that) without paying for the
plant again.  Repetitions are interleaved across runs so that a change of machine load
affects every controller alike, and the per-step times of all repetitions are pooled.
Other programs on the machine still add noise; the report says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from triswerve.experiments.tasks import RunResult, RunTask
from triswerve.io import ProgressFn, no_progress
from triswerve.types import FloatArray, Pose


@dataclass(frozen=True)
class TimingStats:
    """Controller compute time per step, pooled over the repetitions of one run."""

    median_us: float
    """Median [µs]."""
    p99_us: float
    """99th percentile [µs] (linear interpolation)."""
    mean_us: float
    """Mean [µs]."""
    steps: int
    """Steps pooled."""


class ReplayMismatch(RuntimeError):
    """A replay did not reproduce the run's commands (the tracker is not deterministic)."""


def replay_timing(task: RunTask, meas_pose: FloatArray, commands: FloatArray | None = None
                  ) -> FloatArray:
    """Compute time per step [µs] of ``task``'s controller fed ``meas_pose`` (K, 3).

    ``commands`` (the body twists the run commanded, (K, 3)), when given, must be
    reproduced exactly, or :class:`ReplayMismatch` is raised.
    """
    from triswerve.control.factory import make_tracker

    spec = task.controller
    tracker = make_tracker(task.params, spec.tracker_config(), spec.kind,
                           horizon=spec.np if spec.kind == "mpc" else None)
    poses = [Pose.from_array(p) for p in np.asarray(meas_pose, dtype=float)]
    tracker.reset(task.trajectory, poses[0])
    out = np.empty(len(poses))
    cmds = np.empty((len(poses), 3))
    for k, pose in enumerate(poses):
        cmd, info = tracker.compute(k, pose)
        out[k] = info.compute_time_s * 1e6
        cmds[k] = cmd.twist.as_array()
    if commands is not None and not np.array_equal(cmds, np.asarray(commands)):
        raise ReplayMismatch(f"{task.key}: the replay commanded other twists than the run")
    return out


def timing_pass(tasks: Sequence[RunTask], results: dict[str, RunResult], repeats: int,
                progress: ProgressFn = no_progress) -> dict[str, TimingStats]:
    """Replay every task's controller ``repeats`` times here; key -> pooled timing."""
    pooled: dict[str, list[np.ndarray]] = {t.key: [] for t in tasks}
    total, done = len(tasks) * repeats, 0
    for _ in range(repeats):
        for t in tasks:
            r = results[t.key]
            if r.meas_pose is not None and len(r.meas_pose):
                pooled[t.key].append(replay_timing(t, r.meas_pose, r.cmd_twist))
            done += 1
            progress(done, total, "timing replays")
    out = {}
    for key, parts in pooled.items():
        a = np.concatenate(parts) if parts else np.zeros(0)
        if a.size:
            out[key] = TimingStats(float(np.median(a)), float(np.percentile(a, 99)),
                                   float(np.mean(a)), int(a.size))
        else:
            out[key] = TimingStats(math.nan, math.nan, math.nan, 0)
    return out
