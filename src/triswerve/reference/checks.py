"""How close a trajectory comes to the robot's limits (measured on its controls)."""

from __future__ import annotations

import numpy as np

from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

HEADROOM_KEYS = ("yaw_rate", "wheel_speed", "body_accel", "yaw_accel", "wheel_accel")
"""Quantities a path's reference keeps within ``limits.reference_fraction`` of the limit
(the tracker's room to correct); body speed is within its cap (the user's ``--speed`` may
ask for the full limit) and lateral acceleration within the full limit (traction)."""


def sample_usage(params: RobotParams, traj: Trajectory) -> dict[str, FloatArray]:
    """Each limited quantity divided by its limit, per sample (shape (K,) each).

    Computed from the discrete controls (each held for ``dt``): speed, yaw rate and
    wheel speeds directly; lateral acceleration as ``speed^2 |kappa|``; accelerations
    as differences of consecutive controls over ``dt``, charged to both samples of the
    step.
    """
    lim = params.limits
    u = traj.controls
    v = np.hypot(u[:, 0], u[:, 1])
    wheels, _ = inverse_kinematics_many(params, u)
    out = {
        "body_speed": v / lim.max_body_speed,
        "lateral_accel": v**2 * np.abs(traj.kappa) / lim.max_lateral_accel,
        "yaw_rate": np.abs(u[:, 2]) / lim.max_yaw_rate,
        "wheel_speed": np.max(wheels, axis=1) / lim.max_wheel_speed,
    }

    def both_ends(step: FloatArray) -> FloatArray:
        per = np.zeros(len(traj))
        if len(step):
            per[:-1] = step
            per[1:] = np.maximum(per[1:], step)
        return per

    dt = traj.dt
    out["body_accel"] = both_ends(np.abs(np.diff(v)) / dt / lim.max_body_accel)
    out["yaw_accel"] = both_ends(np.abs(np.diff(u[:, 2])) / dt / lim.max_yaw_accel)
    out["wheel_accel"] = both_ends(np.max(np.abs(np.diff(wheels, axis=0)), axis=1, initial=0.0)
                                   / dt / lim.max_wheel_accel)
    return out


def limit_usage(params: RobotParams, traj: Trajectory) -> dict[str, float]:
    """Largest value of each limited quantity divided by its limit (<= 1 is within).

    The maxima of :func:`sample_usage`.

    Returns
    -------
    dict
        Keys ``body_speed``, ``lateral_accel``, ``yaw_rate``, ``wheel_speed``,
        ``body_accel``, ``yaw_accel``, ``wheel_accel`` [1].
    """
    per = sample_usage(params, traj)
    out = {k: float(np.max(per[k])) for k in ("body_speed", "lateral_accel", "yaw_rate",
                                               "wheel_speed")}
    if len(traj) > 1:
        out.update({k: float(np.max(per[k])) for k in ("body_accel", "yaw_accel",
                                                        "wheel_accel")})
    return out


def headroom_excess(params: RobotParams, traj: Trajectory) -> FloatArray:
    """Per sample, the largest ratio of a quantity to what a path's reference promises:
    ``reference_fraction`` of the limit for :data:`HEADROOM_KEYS`, the full limit for
    lateral acceleration (> 1 breaks the promise), shape (K,)."""
    per = sample_usage(params, traj)
    f = params.limits.reference_fraction
    return np.maximum.reduce([per[k] / f for k in HEADROOM_KEYS] + [per["lateral_accel"]])
