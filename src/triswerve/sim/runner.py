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
from triswerve.sim.base import Observation, Plant
from triswerve.sim.runlog import RunLog
from triswerve.types import Pose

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


def _estimate(obs: Observation, last: Pose, params: RobotParams | None, dt: float
              ) -> tuple[Pose, bool]:
    """The pose to give the tracker: the measurement, or dead reckoning when it is lost.

    Dead reckoning integrates the encoders' least-squares twist (forward kinematics)
    with the gyro's yaw rate over one period from the last estimate.
    """
    if obs.pose is not None:
        return obs.pose, True
    if params is not None and obs.modules.n == params.n_modules:
        u, _ = forward_kinematics_many(params, obs.modules.speeds, obs.modules.angles)
        twist = np.array([u[0], u[1], obs.yaw_rate])
    else:
        twist = np.array([0.0, 0.0, obs.yaw_rate])
    return Pose.from_array(se2_exp_step(last.as_array(), twist, dt)), False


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
    est, valid = _estimate(ps.observation, start, params, plant.dt)
    tracker.reset(trajectory, est)

    total = len(trajectory)
    n = ps.true_modules.n
    rows: dict[str, list] = {k: [] for k in (
        "true_pose", "meas_pose", "pose_valid", "cmd_twist", "true_twist", "set_speed",
        "set_angle", "act_speed", "act_angle", "fk_residual", "horizon", "control_horizon",
        "compute_us", "call_us", "status")}
    every = max(1, math.ceil(total / 100))
    steps = 0
    for k in range(total):
        t0 = time.perf_counter()
        cmd, info = tracker.compute(k, est)
        call = time.perf_counter() - t0
        if cmd.modules.n != n:
            raise ValueError(f"tracker returned {cmd.modules.n} module setpoints; plant has {n}")
        # Rows as tuples (np.array stacks them at the end): cheaper than arrays per step.
        tp, tw, ct = ps.true_pose, ps.true_twist, cmd.twist
        rows["true_pose"].append((tp.x, tp.y, tp.theta))
        rows["meas_pose"].append((est.x, est.y, est.theta))
        rows["pose_valid"].append(1.0 if valid else 0.0)
        rows["cmd_twist"].append((ct.vx, ct.vy, ct.omega))
        rows["true_twist"].append((tw.vx, tw.vy, tw.omega))
        rows["set_speed"].append(cmd.modules.speeds)
        rows["set_angle"].append(cmd.modules.angles)
        rows["act_speed"].append(ps.true_modules.speeds)
        rows["act_angle"].append(ps.true_modules.angles)
        rows["fk_residual"].append(float(ps.info.get("fk_residual", math.nan)))
        rows["horizon"].append(info.horizon)
        rows["control_horizon"].append(info.control_horizon)
        rows["compute_us"].append(info.compute_time_s * 1e6)
        rows["call_us"].append(call * 1e6)
        rows["status"].append(info.status)
        steps = k + 1
        if progress is not None and (steps % every == 0 or steps == total):
            progress(steps, total, "steps")
        if k == total - 1:
            break
        ps = plant.step(cmd)
        if ps.terminated:
            break
        est, valid = _estimate(ps.observation, est, params, plant.dt)

    return RunLog(
        t=trajectory.t[:steps], ref_pose=trajectory.states[:steps],
        ref_twist=trajectory.controls[:steps], kappa_ref=trajectory.kappa[:steps],
        true_pose=np.array(rows["true_pose"]).reshape(-1, 3),
        meas_pose=np.array(rows["meas_pose"]).reshape(-1, 3),
        pose_valid=np.array(rows["pose_valid"]),
        cmd_twist=np.array(rows["cmd_twist"]).reshape(-1, 3),
        true_twist=np.array(rows["true_twist"]).reshape(-1, 3),
        set_speed=np.array(rows["set_speed"]).reshape(-1, n),
        set_angle=np.array(rows["set_angle"]).reshape(-1, n),
        act_speed=np.array(rows["act_speed"]).reshape(-1, n),
        act_angle=np.array(rows["act_angle"]).reshape(-1, n),
        fk_residual=np.array(rows["fk_residual"]), horizon=np.array(rows["horizon"], dtype=int),
        control_horizon=np.array(rows["control_horizon"], dtype=int),
        compute_us=np.array(rows["compute_us"]), call_us=np.array(rows["call_us"]),
        status=tuple(rows["status"]),
    )
