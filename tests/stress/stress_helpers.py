"""A synthetic, perfectly tracked run for the stress checker's tests."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from triswerve.robot.params import RobotParams
from triswerve.sim.runlog import RunLog

DT = 0.01


def straight_run(params: RobotParams, duration: float = 4.0, v_max: float = 0.5,
                 accel: float = 1.0) -> RunLog:
    """A log of a robot driving 'duration' seconds along world x, heading 0, exactly on
    its reference: trapezoidal speed, every module straight ahead at the body speed."""
    k = round(duration / DT) + 1
    t = np.arange(k) * DT
    t_ramp = v_max / accel
    v = np.minimum.reduce([accel * t, np.full(k, v_max), accel * np.maximum(t[-1] - t, 0.0)])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * DT)])
    pose = np.column_stack([x, np.zeros(k), np.zeros(k)])
    twist = np.column_stack([v, np.zeros(k), np.zeros(k)])
    n = params.n_modules
    speeds = np.repeat(v[:, None], n, axis=1)
    angles = np.zeros((k, n))
    assert t_ramp < duration / 2
    return RunLog(
        t=t, true_pose=pose, meas_pose=pose, pose_valid=np.ones(k), ref_pose=pose,
        ref_twist=twist, kappa_ref=np.zeros(k), cmd_twist=twist,
        # The plant follows one period late: at rest at step 0.
        true_twist=np.vstack([np.zeros((1, 3)), twist[:-1]]),
        set_speed=speeds, set_angle=angles,
        act_speed=np.vstack([np.zeros((1, n)), speeds[:-1]]), act_angle=angles,
        fk_residual=np.zeros(k), horizon=np.full(k, 10), control_horizon=np.full(k, 5),
        compute_us=np.full(k, 40.0), call_us=np.full(k, 60.0), status=("optimal",) * k,
        guard=np.zeros(k), active=np.zeros(k))


def edited(log: RunLog, **arrays: np.ndarray) -> RunLog:
    """A copy of ``log`` with some fields replaced."""
    return replace(log, **arrays)
