"""The closed loop: measure, compute, apply, once per control period, recording all."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Literal

import numpy as np

from triswerve.control.base import Tracker
from triswerve.errors import ConfigError
from triswerve.geometry import se2_exp_step
from triswerve.io import ProgressFn
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import forward_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Observation, Plant, PlantStep
from triswerve.sim.runlog import RunLog
from triswerve.types import ControlCommand, Pose, SolveInfo

OffsetFrame = Literal["reference", "world"]


def initial_pose(trajectory: Trajectory, offset: Sequence[float] = (0.0, 0.0, 0.0),
                 frame: OffsetFrame = "reference") -> Pose:
    """The start pose: the reference's first pose moved by ``offset = (dx, dy, dtheta)``.

    ``frame="reference"`` reads (dx, dy) in the reference start pose's own frame
    (dx forward along its heading, dy to its left); ``"world"`` reads them in {W}.
    dtheta [rad] is added to the reference heading either way.
    """
    if len(offset) != 3 or not all(math.isfinite(float(v)) for v in offset):
        raise ConfigError(
            f"initial offset: expected 3 finite numbers (dx, dy, dtheta), got {offset!r}")
    dx, dy, dth = (float(v) for v in offset)
    x0, y0, th0 = (float(v) for v in trajectory.states[0])
    if frame == "reference":
        c, s = math.cos(th0), math.sin(th0)
        return Pose(x0 + c * dx - s * dy, y0 + s * dx + c * dy, th0 + dth)
    if frame == "world":
        return Pose(x0 + dx, y0 + dy, th0 + dth)
    raise ConfigError(f"initial offset frame: expected 'reference' or 'world', got {frame!r}")


def estimate_pose(obs: Observation, last: Pose, params: RobotParams | None, dt: float
                  ) -> tuple[Pose, bool]:
    """The pose to give the tracker: the measurement, or dead reckoning when it is lost.

    Dead reckoning integrates the encoders' least-squares twist (forward kinematics)
    with the gyro's yaw rate over one period ``dt`` [s] from the last estimate ``last``
    (without ``params``, or with a module count that does not match: the gyro alone).
    Returns the pose and whether it is a fresh measurement.
    """
    if obs.pose is not None:
        return obs.pose, True
    if params is not None and obs.modules.n == params.n_modules:
        u, _ = forward_kinematics_many(params, obs.modules.speeds, obs.modules.angles)
        twist = np.array([u[0], u[1], obs.yaw_rate])
    else:
        twist = np.array([0.0, 0.0, obs.yaw_rate])
    return Pose.from_array(se2_exp_step(last.as_array(), twist, dt)), False


_STEP_FIELDS = (("true_pose", 3), ("meas_pose", 3), ("pose_valid", 1), ("cmd_twist", 3),
                ("true_twist", 3), ("fk_residual", 1), ("horizon", 1), ("control_horizon", 1),
                ("compute_us", 1), ("call_us", 1), ("guard", 1), ("active", 1),
                ("call_cpu_us", 1))
"""The RunLog fields the loop records per step as one flat tuple of numbers, in order
(a tuple per step is cheaper in the loop than a list per column); :func:`_step_numbers`
builds it."""

_MODULE_FIELDS = ("set_speed", "set_angle", "act_speed", "act_angle")
"""The RunLog fields recorded per step as one tuple of module arrays, in order."""


def _field_slices() -> tuple[dict[str, slice | int], int]:
    out: dict[str, slice | int] = {}
    c = 0
    for name, width in _STEP_FIELDS:
        out[name] = c if width == 1 else slice(c, c + width)
        c += width
    return out, c


_SLICES, _WIDTH = _field_slices()


def _step_numbers(ps: PlantStep, est: Pose, valid: bool, cmd: ControlCommand,
                  info: SolveInfo, call_s: float, cpu_s: float) -> tuple[float, ...]:
    """One step's numbers, in the order and widths of :data:`_STEP_FIELDS`."""
    tp, tw, ct = ps.true_pose, ps.true_twist, cmd.twist
    return (tp.x, tp.y, tp.theta,                                  # true_pose
            est.x, est.y, est.theta,                               # meas_pose
            1.0 if valid else 0.0,                                 # pose_valid
            ct.vx, ct.vy, ct.omega,                                # cmd_twist
            tw.vx, tw.vy, tw.omega,                                # true_twist
            float(ps.info.get("fk_residual", math.nan)),           # fk_residual
            info.horizon or 0, info.control_horizon or 0,          # horizon, control_horizon
            info.compute_time_s * 1e6, call_s * 1e6,               # compute_us, call_us
            info.extra.get("guard", 0.0), info.extra.get("active", 0.0),  # guard, active
            cpu_s * 1e6)                                           # call_cpu_us


class _Recorder:
    """The per-step rows of a run, kept as tuples and stacked into a RunLog at the end."""

    def __init__(self, n_modules: int) -> None:
        self.n = n_modules
        self.numbers: list[tuple[float, ...]] = []
        self.modules: list[tuple[np.ndarray, ...]] = []
        self.statuses: list[str] = []

    def add(self, ps: PlantStep, est: Pose, valid: bool, cmd: ControlCommand,
            info: SolveInfo, call_s: float, cpu_s: float) -> None:
        mc, ma = cmd.modules, ps.true_modules
        self.numbers.append(_step_numbers(ps, est, valid, cmd, info, call_s, cpu_s))
        self.modules.append((mc.speeds, mc.angles, ma.speeds, ma.angles))  # _MODULE_FIELDS
        self.statuses.append(info.status)

    def log(self, trajectory: Trajectory) -> RunLog:
        steps = len(self.statuses)
        num = np.array(self.numbers, dtype=float).reshape(-1, _WIDTH)
        mod = np.array(self.modules, dtype=float).reshape(-1, len(_MODULE_FIELDS), self.n)
        col = {name: num[:, s] for name, s in _SLICES.items()}
        per_module = {name: mod[:, i] for i, name in enumerate(_MODULE_FIELDS)}
        return RunLog(
            t=trajectory.t[:steps], ref_pose=trajectory.states[:steps],
            ref_twist=trajectory.controls[:steps], kappa_ref=trajectory.kappa[:steps],
            **per_module,
            horizon=col.pop("horizon").astype(int),
            control_horizon=col.pop("control_horizon").astype(int),
            status=tuple(self.statuses), **col,
        )


def run_closed_loop(plant: Plant, tracker: Tracker, trajectory: Trajectory, *,
                    seed: int | None = None,
                    initial_offset: Sequence[float] = (0.0, 0.0, 0.0),
                    offset_frame: OffsetFrame = "reference",
                    params: RobotParams | None = None,
                    progress: ProgressFn | None = None) -> RunLog:
    """Track ``trajectory`` with ``tracker`` on ``plant``, one row per reference sample.

    Step k (time t_k = k dt): the tracker receives the pose measured at t_k and
    returns the command for period k, which the plant then applies.  Row k of the log
    holds the state at t_k and that command.  The run has ``len(trajectory)`` rows
    (the last command is recorded, not applied) or fewer if the plant terminates.

    Parameters
    ----------
    plant : Plant
        Reset here with ``seed`` at the offset start pose.
    tracker : Tracker
        Reset here with the trajectory and the first measured pose.
    trajectory : Trajectory
        The reference; its ``dt`` must equal ``plant.dt``.
    seed : int, optional
        Seed of the plant's generator (noise, dropout).
    initial_offset : (dx, dy, dtheta)
        Start-pose offset [m, m, rad] from the reference's first pose; see
        :func:`initial_pose` for ``offset_frame``.
    params : RobotParams, optional
        The robot, for dead reckoning from encoders when a pose update is missing;
        default ``plant.params`` if the plant has it (else gyro-only dead reckoning).
    progress : ProgressFn, optional
        Called about every 1 % of the steps with ``(done, total, "steps")``.

    Notes
    -----
    When an observation carries no pose (dropout, slower sensor), the tracker gets a
    dead-reckoned pose (encoder forward kinematics + gyro from the last estimate) and
    the row's ``pose_valid`` is 0.  If even the first observation has no pose, the
    estimate starts from the nominal start pose.
    """
    if abs(trajectory.dt - plant.dt) > 1e-12:
        raise ConfigError(f"trajectory dt {trajectory.dt:g} s differs from the plant's "
                          f"control period {plant.dt:g} s")
    if params is None:
        params = getattr(plant, "params", None)
    start = initial_pose(trajectory, initial_offset, offset_frame)
    ps = plant.reset(seed=seed, initial_state=start)
    est, valid = estimate_pose(ps.observation, start, params, plant.dt)
    tracker.reset(trajectory, est)

    total = len(trajectory)
    n = ps.true_modules.n
    record = _Recorder(n)
    every = max(1, math.ceil(total / 100))
    for k in range(total):
        t0, c0 = time.perf_counter(), time.thread_time()
        cmd, info = tracker.compute(k, est)
        call, cpu = time.perf_counter() - t0, time.thread_time() - c0
        if cmd.modules.n != n:
            raise ConfigError(f"tracker returned {cmd.modules.n} module setpoints; plant has {n}")
        record.add(ps, est, valid, cmd, info, call, cpu)
        steps = k + 1
        if progress is not None and (steps % every == 0 or steps == total):
            progress(steps, total, "steps")
        if k == total - 1:
            break
        ps = plant.step(cmd)
        if ps.terminated:
            break
        est, valid = estimate_pose(ps.observation, est, params, plant.dt)
    return record.log(trajectory)
