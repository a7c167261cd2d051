"""How close a trajectory comes to the robot's limits (measured on its controls)."""

from __future__ import annotations

import numpy as np

from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams


def limit_usage(traj: Trajectory, params: RobotParams) -> dict[str, float]:
    """Largest value of each limited quantity divided by its limit (<= 1 is within).

    Computed from the discrete controls (each held for ``dt``): speed, yaw rate and
    wheel speeds directly; accelerations as differences of consecutive controls over
    ``dt``; lateral acceleration as ``speed^2 |kappa|``.

    Returns
    -------
    dict
        Keys ``body_speed``, ``lateral_accel``, ``yaw_rate``, ``wheel_speed``,
        ``body_accel``, ``yaw_accel``, ``wheel_accel`` [1].
    """
    lim = params.limits
    u = traj.controls
    v = np.hypot(u[:, 0], u[:, 1])
    wheels, _ = inverse_kinematics_many(params, u)
    out = {
        "body_speed": float(np.max(v)) / lim.max_body_speed,
        "lateral_accel": float(np.max(v**2 * np.abs(traj.kappa))) / lim.max_lateral_accel,
        "yaw_rate": float(np.max(np.abs(u[:, 2]))) / lim.max_yaw_rate,
        "wheel_speed": float(np.max(wheels)) / lim.max_wheel_speed,
    }
    if len(traj) > 1:
        du = np.diff(u, axis=0) / traj.dt
        out["body_accel"] = float(np.max(np.abs(np.diff(v)))) / traj.dt / lim.max_body_accel
        out["yaw_accel"] = float(np.max(np.abs(du[:, 2]))) / lim.max_yaw_accel
        out["wheel_accel"] = (float(np.max(np.abs(np.diff(wheels, axis=0)))) / traj.dt
                              / lim.max_wheel_accel)
    return out
