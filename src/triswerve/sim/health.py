"""Did a closed-loop run work?  One verdict per run, with the reasons, from its log.

A run is *healthy* when it completed (every reference sample was reached, no safety stop,
no tip-over), every recorded pose and command is finite, and the robot never strayed
further from the time-indexed reference than ``max_deviation_m`` beyond its start error
(a start offset is not a divergence; growing away from the reference is).

Guard activations (a post-solve clip, the module commander's rate limit or desaturation
changing the QP's command) and steps with active constraints are counted and reported but
do not by themselves make a run unhealthy: the command sent was within the limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from triswerve.errors import ConfigError
from triswerve.reference.trajectory import Trajectory
from triswerve.sim.runlog import RunLog
from triswerve.types import JsonObject

DEFAULT_MAX_DEVIATION_M = 0.5
"""Default divergence threshold [m] beyond the start error (``--max-deviation``)."""


@dataclass(frozen=True)
class RunHealth:
    """The verdict on one run (see the module docstring)."""

    healthy: bool
    """True when the run completed without divergence, non-finite values or a stop."""
    completed: bool
    """True when the log has a row for every reference sample."""
    reasons: tuple[str, ...]
    """One line per thing that went wrong (empty when healthy)."""
    max_deviation_m: float
    """Largest distance from the robot to the time-indexed reference position [m]."""
    start_deviation_m: float
    """That distance at the first step [m] (the start offset)."""
    diverged_at_s: float | None
    """First time the deviation exceeded start + max_deviation [s]; None if never."""
    guard_activations: int
    """Steps whose command a post-solve guard changed."""
    constrained_steps: int
    """Steps with at least one active inequality constraint in the QP."""
    solver_failures: int
    """Steps whose solver status was not ``optimal`` (a fallback was applied)."""
    non_finite_steps: int
    """Steps with a non-finite pose or command."""

    def as_dict(self) -> JsonObject:
        """JSON-ready fields (reasons as a list)."""
        d = asdict(self)
        d["reasons"] = list(self.reasons)
        return d


def assess_run(log: RunLog, trajectory: Trajectory, *,
               max_deviation_m: float = DEFAULT_MAX_DEVIATION_M,
               stop_time_s: float | None = None, stop_reason: str | None = None,
               faults: Sequence[str] = ()) -> RunHealth:
    """The health of a run of ``log`` against the ``trajectory`` it tracked.

    Parameters
    ----------
    log : RunLog
        The run.
    trajectory : Trajectory
        The reference it tracked.
    max_deviation_m : float
        Divergence threshold beyond the start deviation [m].
    stop_time_s, stop_reason : optional
        A safety watchdog's stop (a ``FaultyPlant``'s ``stop_time`` / ``stop_reason``).
    faults : sequence of str
        Injected fault kinds, named in the reasons so a reader knows why a run failed.
    """
    if not (max_deviation_m > 0 and math.isfinite(max_deviation_m)):
        raise ConfigError(f"max_deviation_m: expected a positive number, got {max_deviation_m!r}")
    k = len(log)
    reasons: list[str] = []
    completed = k == len(trajectory)
    pose = np.asarray(log.true_pose, dtype=float)
    cmd = np.hstack([log.cmd_twist, log.set_speed, log.set_angle])
    bad = ~(np.all(np.isfinite(pose), axis=1) & np.all(np.isfinite(cmd), axis=1))
    non_finite = int(np.count_nonzero(bad))
    ref = np.asarray(trajectory.states[:k, :2], dtype=float)
    dev = np.hypot(*(pose[:, :2] - ref).T) if k else np.zeros(0)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    start = float(dev[0]) if k else 0.0
    over = np.flatnonzero(dev > start + max_deviation_m)
    diverged_at = float(log.t[over[0]]) if over.size else None
    fault_note = f" (faults: {', '.join(faults)})" if faults else ""
    if stop_time_s is not None:
        reasons.append(f"safety stop at t = {stop_time_s:.2f} s ({stop_reason} watchdog)"
                       f"{fault_note}")
    if not completed:
        reasons.append(f"run ended after {k} of {len(trajectory)} steps{fault_note}")
    if non_finite:
        reasons.append(f"{non_finite} steps with a non-finite pose or command")
    if diverged_at is not None:
        reasons.append(f"diverged: {float(np.max(dev)):.3f} m from the reference "
                       f"(start {start:.3f} m + limit {max_deviation_m:g} m exceeded at "
                       f"t = {diverged_at:.2f} s){fault_note}")
    return RunHealth(
        healthy=not reasons, completed=completed, reasons=tuple(reasons),
        max_deviation_m=float(np.max(dev)) if k else 0.0, start_deviation_m=start,
        diverged_at_s=diverged_at,
        guard_activations=int(np.count_nonzero(np.asarray(log.guard) > 0)),
        constrained_steps=int(np.count_nonzero(np.asarray(log.active) > 0)),
        solver_failures=log.solver_failures, non_finite_steps=non_finite,
    )
