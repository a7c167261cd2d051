"""Independent checks of one closed-loop run, from its log alone.

The tracker keeps its own books (guard flags, active constraints, solver status, the
health verdict of :mod:`triswerve.sim.health`); none of them is read here.  Every check
recomputes what it needs from the logged poses, twists and set points, so a tracker
that clips a command and forgets to say so, or says so and sends it anyway, is caught.

=================  =========================================================================
check              fails when (limits from ``RobotParams.limits``, tolerance ``rel_tol``)
=================  =========================================================================
``finite``         any logged pose, twist or set point is NaN or infinite
``body_speed``     |(vx_cmd, vy_cmd)| > max_body_speed
``yaw_rate``       |omega_cmd| > max_yaw_rate
``wheel_speed``    |v_set_i| > max_wheel_speed
``wheel_accel``    |v_set_i(k) − v_set_i(k−1)| > max_wheel_accel · dt
``steer_rate``     |δ_set_i(k) − δ_set_i(k−1)| > max_steer_rate · dt (continuous angles,
                   not wrapped: a 2π jump is a full turn of the module)
``body_accel``     |R(θ_k) v_k − R(θ_{k−1}) v_{k−1}| > max_body_accel · dt: the commanded
                   translational velocity's change in {W} (norm; θ the heading the
                   commands imply: the start heading turned by the commanded yaw rates)
``yaw_accel``      |omega_cmd(k) − omega_cmd(k−1)| > max_yaw_accel · dt
``complete``       the log is shorter than the reference (the plant stopped the run)
``divergence``     |p − p_ref(t)| > its start value + ``max_deviation_m`` at some step
``convergence``    at the end: position error > ``final_position_m`` or heading error
                   > ``final_heading_rad``; or |lateral error| > ``tail_lateral_m``
                   anywhere in the last ``tail_fraction`` of the run
``step_time``      a ``tracker.compute`` call took longer than ``slow_step_us`` of CPU time
                   (the thread's, where the log measured it, else wall time) in the run
                   and again in every replay of the same case (preemption does not count
                   as CPU time, and other machine noise is not repeatable; a slow step
                   that is, is the tracker's)
``replay``         a replay of the same case gave different commands (not reproducible)
=================  =========================================================================

Step 0's increments are taken from the state before the first command: the plant's
twist, wheel speeds and steering angles at t = 0 (at rest, modules where they park).
The lateral error is the signed distance to the nearest point of the logged reference
path (a brute-force oracle, independent of :mod:`triswerve.analysis.metrics`).
With a fault injected, ``complete``, ``divergence`` and ``convergence`` failures are
*excused* (a fault may rightly stop or push the robot); the limit checks still apply.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Literal

import numpy as np

from triswerve.errors import ConfigError, LogError
from triswerve.geometry import wrap_angle
from triswerve.robot.params import RobotParams
from triswerve.sim.runlog import RunLog
from triswerve.stress.measures import increments, path_errors, world_velocity_increments
from triswerve.types import DEFAULT_DT, FloatArray, JsonObject

LIMIT_CHECKS = ("body_speed", "yaw_rate", "wheel_speed", "wheel_accel", "steer_rate",
                "body_accel", "yaw_accel")
"""Checks of the commands against the robot's limits (worst value / limit reported)."""
CHECKS = ("finite", *LIMIT_CHECKS, "complete", "divergence", "convergence", "step_time",
          "replay")
"""Every check, in report order; a failure's kind is its check's name."""
EXCUSABLE = ("complete", "divergence", "convergence")
"""Checks whose failure a fault excuses."""

Status = Literal["pass", "fail", "excused"]


@dataclass(frozen=True)
class CheckSettings:
    """Thresholds of the run checks (see the module docstring)."""

    rel_tol: float = 1e-6
    """Relative tolerance on every limit [-]."""
    max_deviation_m: float = 0.5
    """Divergence: growth of the time-indexed deviation beyond its start value [m]."""
    final_position_m: float = 0.02
    """Convergence: largest position error at the last step [m]."""
    final_heading_rad: float = 0.05
    """Convergence: largest heading error at the last step [rad]."""
    tail_lateral_m: float = 0.05
    """Convergence: largest |lateral error| in the tail of the run [m]."""
    tail_fraction: float = 0.2
    """Convergence: the tail's share of the run [-]."""
    slow_step_us: float = 1000.0
    """Step time: a slower ``tracker.compute`` call counts [µs]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"stress.checks.{f.name}: expected a positive number, "
                                  f"got {v!r}")
        if self.tail_fraction > 1:
            raise ConfigError(f"stress.checks.tail_fraction: expected a fraction in (0, 1], "
                              f"got {self.tail_fraction!r}")


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check on one run."""

    name: str
    """Which check (:data:`CHECKS`)."""
    status: Status
    """``pass``, ``fail``, or ``excused`` (failed, but a fault was injected)."""
    worst: float
    """Worst value over its limit [-] (> 1 + rel_tol fails; NaN where no ratio applies)."""
    steps: int
    """Steps that broke it."""
    first_step: int | None
    """First step that broke it, or None."""
    reason: str
    """One line saying what went wrong (empty when it passed)."""

    @property
    def failed(self) -> bool:
        """True when the check failed (and no fault excuses it)."""
        return self.status == "fail"


@dataclass(frozen=True)
class RunVerdict:
    """Every check of one run, and the measurements behind them."""

    checks: tuple[CheckResult, ...]
    """One result per check, in :data:`CHECKS` order."""
    lateral_max_m: float
    """Largest |lateral error| [m]."""
    deviation_max_m: float
    """Largest time-indexed distance to the reference [m]."""
    start_deviation_m: float
    """That distance at step 0 (the start offset) [m]."""
    final_position_error_m: float
    """Distance to the reference at the last step [m]."""
    final_heading_error_rad: float
    """|heading error| at the last step [rad]."""
    tail_lateral_max_m: float
    """Largest |lateral error| in the tail [m]."""
    body_increment_ratio: float
    """Largest per-axis change of (vx_cmd, vy_cmd) in {B} over max_body_accel · dt: the
    bound the body model's QP enforces (information, not a check: the robot's limit is
    the {W} acceleration of ``body_accel``)."""
    step_max_us: float
    """Slowest ``tracker.compute`` call of the run [µs]."""
    slow_steps: int
    """Steps slower than ``slow_step_us`` in the run."""
    slow_steps_confirmed: int
    """Of those, the ones slow again in every replay."""

    @property
    def passed(self) -> bool:
        """True when no check failed."""
        return not any(c.failed for c in self.checks)

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        """The failed checks."""
        return tuple(c for c in self.checks if c.failed)

    def check(self, name: str) -> CheckResult:
        """The result of check ``name``."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def as_dict(self) -> JsonObject:
        """JSON-ready fields (NaN ratios as None)."""
        d = asdict(self)
        for c in d["checks"]:
            c["worst"] = None if not math.isfinite(c["worst"]) else c["worst"]
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in d.items()}


def _result(name: str, worst: float, bad: np.ndarray, reason: str) -> CheckResult:
    hits = np.flatnonzero(bad)
    if not hits.size:
        return CheckResult(name, "pass", worst, 0, None, "")
    return CheckResult(name, "fail", worst, int(hits.size), int(hits[0]), reason)


def _percent(ratio: float) -> str:
    """A ratio as a percentage with the digits that show it is over 100 %."""
    return f"{100 * ratio:.3f} %" if ratio < 1.01 else f"{100 * ratio:.0f} %"


def _ratio_check(name: str, ratio: np.ndarray, what: str, tol: float, t: np.ndarray
                 ) -> CheckResult:
    """Fail where ``ratio`` (K,) or (K, N) exceeds 1 + tol; NaN steps belong to ``finite``."""
    r = np.asarray(ratio, dtype=float).reshape(len(t), -1)
    per_step = np.max(np.where(np.isfinite(r), r, 0.0), axis=1)
    worst = float(np.max(per_step))
    bad = per_step > 1.0 + tol
    reason = ""
    if np.any(bad):
        reason = (f"{what} at {_percent(worst)} of its limit at t = "
                  f"{t[int(np.argmax(per_step))]:.2f} s ({int(np.count_nonzero(bad))} steps "
                  f"over, first at t = {t[int(np.argmax(bad))]:.2f} s)")
    return _result(name, worst, bad, reason)


def limit_checks(log: RunLog, params: RobotParams, tol: float) -> list[CheckResult]:
    """The commands against every limit (:data:`LIMIT_CHECKS`, in that order)."""
    lim = params.limits
    dt = float(log.t[1] - log.t[0]) if len(log) > 1 else DEFAULT_DT
    cmd = np.asarray(log.cmd_twist, dtype=float)
    v_set = np.asarray(log.set_speed, dtype=float)
    d_set = np.asarray(log.set_angle, dtype=float)
    # The heading the commands themselves imply: the start heading turned by every
    # commanded yaw rate (a limit on commands is judged on the command stream, not on
    # how a lagging or noisy plant happened to turn).
    th = float(log.true_pose[0, 2]) + np.concatenate([[0.0], np.cumsum(cmd[:-1, 2]) * dt])
    t = np.asarray(log.t, dtype=float)
    # Step 0 from the state before the first command (the plant's, at rest).
    twist0 = np.asarray(log.true_twist[0], dtype=float)
    ratios = {
        "body_speed": (np.hypot(cmd[:, 0], cmd[:, 1]) / lim.max_body_speed, "body speed"),
        "yaw_rate": (np.abs(cmd[:, 2]) / lim.max_yaw_rate, "yaw rate"),
        "wheel_speed": (np.abs(v_set) / lim.max_wheel_speed, "wheel speed"),
        "wheel_accel": (np.abs(increments(v_set, log.act_speed[0]))
                        / (lim.max_wheel_accel * dt), "wheel speed change"),
        "steer_rate": (np.abs(increments(d_set, log.act_angle[0]))
                       / (lim.max_steer_rate * dt), "steering change"),
        "body_accel": (world_velocity_increments(th, cmd, float(th[0]), twist0)
                       / (lim.max_body_accel * dt), "velocity change in {W}"),
        "yaw_accel": (np.abs(increments(cmd[:, 2], twist0[2])) / (lim.max_yaw_accel * dt),
                      "yaw-rate change"),
    }
    return [_ratio_check(name, *ratios[name], tol, t) for name in LIMIT_CHECKS]


def check_run(log: RunLog, params: RobotParams, *, reference_steps: int,
              faulted: bool = False, settings: CheckSettings | None = None,
              replays: Sequence[RunLog] = ()) -> RunVerdict:
    """Check one run (see the module docstring).

    Parameters
    ----------
    log : RunLog
        The run.
    params : RobotParams
        The robot whose limits apply.
    reference_steps : int
        Samples in the reference (a complete run logs one row per sample).
    faulted : bool
        A fault was injected: ``complete``, ``divergence`` and ``convergence`` failures
        are excused.
    settings : CheckSettings, optional
        Thresholds.
    replays : sequence of RunLog
        Re-runs of the same case, for the step-time confirmation and the replay check.
    """
    cfg = settings or CheckSettings()
    k = len(log)
    if k == 0:
        raise LogError("check_run: the log has no steps")
    t = np.asarray(log.t, dtype=float)
    pose = np.asarray(log.true_pose, dtype=float)
    ref = np.asarray(log.ref_pose, dtype=float)
    checks = [_finite(log)]
    checks += limit_checks(log, params, cfg.rel_tol)
    dev = np.hypot(*(pose[:, :2] - ref[:, :2]).T)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    finite = np.all(np.isfinite(pose[:, :2]), axis=1)
    lateral = np.full(k, np.inf)  # a non-finite position is infinitely far off
    lateral[finite] = np.abs(path_errors(pose[finite, :2], ref[:, :2]))
    tail = lateral[math.floor((1.0 - cfg.tail_fraction) * k):]
    final_pos = float(dev[-1])
    final_head = float(abs(wrap_angle(pose[-1, 2] - ref[-1, 2])))
    if not math.isfinite(final_head):
        final_head = math.inf
    excusable = [
        _complete(k, reference_steps, t),
        _divergence(dev, cfg.max_deviation_m, t),
        _convergence(final_pos, final_head, tail, cfg),
    ]
    if faulted:
        excusable = [c if c.status == "pass" else
                     CheckResult(c.name, "excused", c.worst, c.steps, c.first_step,
                                 c.reason + " (fault injected)") for c in excusable]
    checks += excusable
    step, slow, confirmed = _step_time(log, replays, cfg.slow_step_us)
    checks += [step, _replay(log, replays)]
    cmd = np.asarray(log.cmd_twist[:, :2], dtype=float)
    body_inc = np.abs(increments(cmd, log.true_twist[0, :2])) / (
        params.limits.max_body_accel * (float(t[1] - t[0]) if k > 1 else DEFAULT_DT))
    return RunVerdict(
        checks=tuple(checks), lateral_max_m=float(np.max(lateral)),
        deviation_max_m=float(np.max(dev)), start_deviation_m=float(dev[0]),
        final_position_error_m=final_pos, final_heading_error_rad=final_head,
        tail_lateral_max_m=float(np.max(tail)) if tail.size else 0.0,
        body_increment_ratio=float(np.nanmax(body_inc)) if np.isfinite(body_inc).any()
        else math.nan,
        step_max_us=float(np.nanmax(log.call_us)), slow_steps=slow,
        slow_steps_confirmed=confirmed)


def _finite(log: RunLog) -> CheckResult:
    blocks = [log.true_pose, log.meas_pose, log.cmd_twist, log.true_twist, log.set_speed,
              log.set_angle, log.act_speed, log.act_angle]
    ok = np.all(np.isfinite(np.hstack([np.asarray(b, dtype=float).reshape(len(log), -1)
                                       for b in blocks])), axis=1)
    bad = ~ok
    reason = ""
    if np.any(bad):
        reason = (f"{int(np.count_nonzero(bad))} steps with a NaN or infinite pose, twist or "
                  f"set point, first at t = {log.t[int(np.argmax(bad))]:.2f} s")
    return _result("finite", math.nan, bad, reason)


def _complete(k: int, expected: int, t: np.ndarray) -> CheckResult:
    if k >= expected:
        return CheckResult("complete", "pass", math.nan, 0, None, "")
    return CheckResult("complete", "fail", math.nan, 1, k,
                       f"run ended after {k} of {expected} steps (t = {t[-1]:.2f} s)")


def _divergence(dev: np.ndarray, limit: float, t: np.ndarray) -> CheckResult:
    start = float(dev[0])
    bad = dev > start + limit
    worst = float(np.max(dev) - start) / limit
    reason = ""
    if np.any(bad):
        reason = (f"diverged: {float(np.max(dev)):.3f} m from the reference (start "
                  f"{start:.3f} m + {limit:g} m exceeded at t = {t[int(np.argmax(bad))]:.2f} s)")
    return _result("divergence", worst, bad, reason)


def _convergence(final_pos: float, final_head: float, tail: np.ndarray,
                 cfg: CheckSettings) -> CheckResult:
    tail_max = float(np.max(tail)) if tail.size else 0.0
    worst = max(final_pos / cfg.final_position_m, final_head / cfg.final_heading_rad,
                tail_max / cfg.tail_lateral_m)
    parts = []
    if not final_pos <= cfg.final_position_m:
        parts.append(f"final position error {1e3 * final_pos:.1f} mm > "
                     f"{1e3 * cfg.final_position_m:g} mm")
    if not final_head <= cfg.final_heading_rad:
        parts.append(f"final heading error {math.degrees(final_head):.1f} deg > "
                     f"{math.degrees(cfg.final_heading_rad):.1f} deg")
    if not tail_max <= cfg.tail_lateral_m:
        parts.append(f"lateral error {1e3 * tail_max:.1f} mm in the last "
                     f"{100 * cfg.tail_fraction:g} % > {1e3 * cfg.tail_lateral_m:g} mm")
    reason = "not converged: " + "; ".join(parts) if parts else ""
    return CheckResult("convergence", "fail" if parts else "pass", worst, int(bool(parts)),
                       None, reason)


def step_times(log: RunLog) -> FloatArray:
    """Each ``tracker.compute`` call's library time [µs]: its thread CPU time where the log
    measured it (on a loaded machine the wall time is set by preemption: 4-13 ms calls of
    a 0.5 ms step were seen with five processes on two cores), else its wall time."""
    wall = np.asarray(log.call_us, dtype=float)
    cpu = np.asarray(log.call_cpu_us, dtype=float)
    return np.where(np.isfinite(cpu), cpu, wall)


def slow_steps(log: RunLog, threshold_us: float) -> np.ndarray:
    """Indices of the steps whose ``tracker.compute`` call took longer than the threshold
    (:func:`step_times`)."""
    return np.flatnonzero(step_times(log) > threshold_us)


def _step_time(log: RunLog, replays: Sequence[RunLog], threshold: float
               ) -> tuple[CheckResult, int, int]:
    """Slow steps of the run, and those slow again in every replay.

    A step's confirmed time is the least over the run and its replays (the time the
    machine's noise did not add to).  Without a replay a slow step cannot be told from
    noise: it is counted, and does not fail the check.
    """
    call = step_times(log)
    timed = [call]
    for r in replays:
        again = np.full(len(call), np.nan)
        n = min(len(r), len(call))
        again[:n] = step_times(r)[:n]
        timed.append(again)
    least = np.min(np.vstack(timed), axis=0)  # NaN where a replay ended early
    slow = call > threshold
    confirmed = least > threshold if replays else np.zeros(len(call), dtype=bool)
    worst = float(np.nanmax(least if replays else call)) / threshold
    reason = ""
    if np.any(confirmed):
        reason = (f"{int(np.count_nonzero(confirmed))} steps slower than {threshold:g} us in "
                  f"the run and {len(replays)} replay(s) (slowest {float(np.max(call)):.0f} us, "
                  f"first at t = {log.t[int(np.argmax(confirmed))]:.2f} s)")
    return (_result("step_time", worst, confirmed, reason), int(np.count_nonzero(slow)),
            int(np.count_nonzero(confirmed)))


def _replay(log: RunLog, replays: Sequence[RunLog]) -> CheckResult:
    for r in replays:
        same = len(r) == len(log) and all(
            np.array_equal(np.asarray(getattr(r, f)), np.asarray(getattr(log, f)),
                           equal_nan=True)
            for f in ("cmd_twist", "set_speed", "set_angle", "true_pose"))
        if not same:
            return CheckResult("replay", "fail", math.nan, 1, None,
                               "a replay of the same case gave different commands or poses")
    return CheckResult("replay", "pass", math.nan, 0, None, "")
