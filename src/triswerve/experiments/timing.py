"""Compute time per step, measured in a dedicated serial pass in the main process, under
two accountings, in a way whose comparisons do not flip between runs.

Times measured inside parallel workers include the other workers' load, so the compute
columns of Table 2 and of the trade-off come from here instead.  After the parallel
sweeps, each run's controller is *replayed* here: a fresh tracker is reset and fed,
step by step, the very poses the run gave its tracker.  The tracker is deterministic, so
the replay repeats the run's computations exactly (same QPs, same active sets, same
commands — :func:`replay_timing` checks that) without paying for the plant again.

Two accountings (:data:`ACCOUNTINGS`):

* ``prebuilt`` — the library's trackers: the body model's condensed costs are built
  ahead of use (:mod:`triswerve.control.prebuilt`), the first two blocks at reset and the
  rest one bounded task per period (inside the per-step time).  The reset's share is
  reported amortised per step beside it (``reset_us / steps``).
* ``online`` — the cost condensed every period from the linearised reference, what the
  paper's controller and an MCU without the memory for prebuilt costs do: here compute
  grows with Np every step.  The commands agree with the prebuilt run's to round-off
  (checked at 1e-9).

Noise: repetitions are interleaved across runs (a change of machine load affects every
controller alike); a run's compute is the *minimum over the repetitions* of each
repetition's median (the least disturbed repetition), its spread the range of those
medians; the worst case (p99.9, max) is taken over the per-step minimum across
repetitions, which removes a spike that hit one repetition but not the computation
itself.  :func:`compare` states a difference only when it exceeds both spreads.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from triswerve.experiments.tasks import RunResult, RunTask, TaskKey, run_record
from triswerve.io import ProgressFn, no_progress
from triswerve.types import FloatArray, Pose

ACCOUNTINGS = ("prebuilt", "online")
"""Compute accountings: costs prebuilt ahead (the library), condensed every step."""
ONLINE_TOLERANCE = 1e-9
"""Largest difference [m/s, rad/s] allowed between the online replay's commands and the
run's (the prebuilt costs equal the online ones to round-off, not bit for bit)."""


@dataclass(frozen=True)
class TimingStats:
    """Controller compute time per step of one run under one accounting."""

    median_us: float
    """min over the repetitions of each repetition's median [µs]."""
    spread_us: float
    """max - min of the repetitions' medians [µs] (0 for one repetition)."""
    p99_us: float
    """99th percentile of the per-step minimum over repetitions [µs]."""
    p999_us: float
    """99.9th percentile of the same [µs]."""
    max_us: float
    """Largest per-step minimum over repetitions [µs]."""
    mean_us: float
    """Mean of the per-step minimum over repetitions [µs]."""
    reset_us: float
    """min over the repetitions of the reset's time [µs] (linearisation and, prebuilt,
    the first two blocks of costs)."""
    steps: int
    """Steps per repetition."""
    repeats: int
    """Repetitions."""

    @property
    def amortised_us(self) -> float:
        """The reset's time spread over the run's steps [µs/step]."""
        return self.reset_us / self.steps if self.steps else math.nan

    @property
    def total_us(self) -> float:
        """Median per step plus the amortised reset [µs]."""
        return self.median_us + self.amortised_us

    @classmethod
    def from_samples(cls, per_step: Sequence[FloatArray], resets: Sequence[float]
                     ) -> TimingStats:
        """Stats of repetitions ``per_step`` (each (K,) [µs]) and their reset times [µs]."""
        if not per_step or not per_step[0].size:
            nan = math.nan
            return cls(nan, nan, nan, nan, nan, nan, nan, 0, len(per_step))
        a = np.stack([np.asarray(p, dtype=float) for p in per_step])
        meds = np.median(a, axis=1)
        low = a.min(axis=0)
        return cls(median_us=float(meds.min()), spread_us=float(meds.max() - meds.min()),
                   p99_us=float(np.percentile(low, 99)),
                   p999_us=float(np.percentile(low, 99.9)), max_us=float(low.max()),
                   mean_us=float(low.mean()), reset_us=float(min(resets)),
                   steps=int(a.shape[1]), repeats=int(a.shape[0]))


@dataclass(frozen=True)
class ComputeSummary:
    """The compute columns of one timed run (Table 2 and the trade-off share them): both
    accountings' :class:`TimingStats` reduced to what the tables show [µs]; NaN where the
    run was not timed."""

    median_us: float = math.nan
    """Prebuilt costs: median per step (min over repetitions)."""
    spread_us: float = math.nan
    """Prebuilt costs: range of the repetitions' medians."""
    p99_us: float = math.nan
    """Prebuilt costs: 99th percentile per step."""
    p999_us: float = math.nan
    """Prebuilt costs: 99.9th percentile per step."""
    max_us: float = math.nan
    """Prebuilt costs: largest step."""
    amortised_us: float = math.nan
    """The reset's prebuild spread over the run's steps [µs/step]."""
    online_median_us: float = math.nan
    """Cost condensed every step: median per step."""
    online_spread_us: float = math.nan
    """Cost condensed every step: range of the repetitions' medians."""
    online_p999_us: float = math.nan
    """Cost condensed every step: 99.9th percentile per step."""
    online_max_us: float = math.nan
    """Cost condensed every step: largest step."""

    @classmethod
    def from_stats(cls, stats: dict[str, TimingStats] | None) -> ComputeSummary:
        """From a timing pass's accounting -> stats of one run (None: not timed)."""
        pb, on = (stats or {}).get("prebuilt"), (stats or {}).get("online")
        out = cls()
        if pb is not None:
            out = replace(out, median_us=pb.median_us, spread_us=pb.spread_us,
                          p99_us=pb.p99_us, p999_us=pb.p999_us, max_us=pb.max_us,
                          amortised_us=pb.amortised_us)
        if on is not None:
            out = replace(out, online_median_us=on.median_us, online_spread_us=on.spread_us,
                          online_p999_us=on.p999_us, online_max_us=on.max_us)
        return out

    def cost(self, accounting: str) -> tuple[float, float]:
        """(compute [µs/step], spread [µs]) under ``accounting``: ``prebuilt`` is the
        per-step median plus the amortised prebuild, ``online`` the online median."""
        if accounting == "online":
            return self.online_median_us, self.online_spread_us
        return self.median_us + self.amortised_us, self.spread_us


def compare(a: float, spread_a: float, b: float, spread_b: float) -> int:
    """-1 if ``a`` is cheaper than ``b`` by more than both spreads, 1 if dearer, 0 within
    noise.  A spread is never taken below 5 % of the value: with few repetitions a range
    can come out near zero by chance."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return 0
    noise = max(spread_a, 0.05 * a) + max(spread_b, 0.05 * b)
    if a < b - noise:
        return -1
    if a > b + noise:
        return 1
    return 0


class ReplayMismatch(RuntimeError):
    """A replay did not reproduce the run's commands (the tracker is not deterministic)."""


def replay_timing(task: RunTask, meas_pose: FloatArray, commands: FloatArray | None = None,
                  accounting: str = "prebuilt") -> tuple[FloatArray, float]:
    """Compute time per step [µs] of ``task``'s controller fed ``meas_pose`` (K, 3), and
    the reset's time [µs], under ``accounting`` (:data:`ACCOUNTINGS`).

    ``commands`` (the body twists the run commanded, (K, 3)), when given, must be
    reproduced (exactly for ``prebuilt``, to :data:`ONLINE_TOLERANCE` online), or
    :class:`ReplayMismatch` is raised.
    """
    if accounting not in ACCOUNTINGS:
        raise ValueError(f"accounting: expected one of {ACCOUNTINGS}, got {accounting!r}")
    from triswerve.control.mpc import LtvMpc

    tracker = task.controller.make(task.params)
    poses = [Pose.from_array(p) for p in np.asarray(meas_pose, dtype=float)]
    t0 = time.perf_counter()
    tracker.reset(task.trajectory, poses[0])
    if accounting == "online" and isinstance(tracker, LtvMpc):
        # Without its prebuilt costs the tracker condenses each period from the
        # linearised reference (LtvMpc._cost, the definition the prebuilt costs are
        # tested against); the reset's prebuild then is not part of this accounting.
        if "_prebuilt" not in vars(tracker):  # never time the prebuilt path as online
            raise RuntimeError("online accounting: LtvMpc no longer holds '_prebuilt'")
        tracker._prebuilt = None
        reset_us = 0.0
    else:
        reset_us = (time.perf_counter() - t0) * 1e6
    out = np.empty(len(poses))
    cmds = np.empty((len(poses), 3))
    for k, pose in enumerate(poses):
        cmd, info = tracker.compute(k, pose)
        out[k] = info.compute_time_s * 1e6
        cmds[k] = cmd.twist.as_array()
    if commands is not None:
        ref = np.asarray(commands)
        same = np.array_equal(cmds, ref) if accounting == "prebuilt" else \
            bool(np.all(np.abs(cmds - ref) <= ONLINE_TOLERANCE))
        if not same:
            raise ReplayMismatch(f"{task.key}: the {accounting} replay commanded other "
                                 f"twists than the run")
    return out, reset_us


def timing_pass(tasks: Sequence[RunTask], results: dict[TaskKey, RunResult], repeats: int,
                progress: ProgressFn = no_progress,
                accountings: Sequence[str] = ACCOUNTINGS
                ) -> dict[TaskKey, dict[str, TimingStats]]:
    """Replay every task's controller ``repeats`` times per accounting, interleaved;
    key -> accounting -> stats.  Tasks with the same run record
    (:func:`~triswerve.experiments.tasks.run_record`: the same run under other names)
    are replayed once and share the stats."""
    record = {t.key: run_record(t) for t in tasks}
    unique: dict[str, RunTask] = {}
    for t in tasks:
        unique.setdefault(record[t.key], t)
    samples: dict[tuple[str, str], list[FloatArray]] = {}
    resets: dict[tuple[str, str], list[float]] = {}
    total, done = len(unique) * repeats * len(accountings), 0
    for _ in range(repeats):
        for acc in accountings:
            for rec, t in unique.items():
                r = results[t.key]
                if r.meas_pose is not None and len(r.meas_pose):
                    us, rs = replay_timing(t, r.meas_pose, r.cmd_twist, acc)
                    samples.setdefault((rec, acc), []).append(us)
                    resets.setdefault((rec, acc), []).append(rs)
                done += 1
                progress(done, total, "timing replays")
    stats = {rec: {acc: TimingStats.from_samples(samples.get((rec, acc), []),
                                                 resets.get((rec, acc), [0.0]))
                   for acc in accountings} for rec in unique}
    return {t.key: stats[record[t.key]] for t in tasks}
