"""Is a reference within the robot's limits?  Measured from its samples alone.

A stress case must be trackable: if its reference asked for more than the robot can do,
a failure would blame the tracker for the reference.  :func:`reference_ratios` measures
every limited quantity of a :class:`~triswerve.reference.trajectory.Trajectory` (each
control held for ``dt``, the robot at rest before ``t = 0``) as a fraction of the
robot's limit; :func:`reference_violations` compares them with what a reference may use:

==================  =========================================================  ==========
quantity            measured as                                                allowed
==================  =========================================================  ==========
``body_speed``      |(vx, vy)|                                                 1
``yaw_rate``        |ω|                                                        f
``wheel_speed``     |v_i| by inverse kinematics                                f
``body_accel``      |R(θ_k) v_k − R(θ_{k−1}) v_{k−1}| / dt (in {W}, norm)      f
``yaw_accel``       |ω_k − ω_{k−1}| / dt                                       f
``wheel_accel``     |v_i(k) − v_i(k−1)| / dt (signed, δ / δ + π continuous)    f
``steer_rate``      |δ_i(k) − δ_i(j)| / ((k − j) dt), j its last moving step   f
==================  =========================================================  ==========

``f`` is ``limits.reference_fraction``: the headroom the project's own speed profiles
keep for the tracker (README, "References keep headroom").  Body speed may use the full
limit, as in the speed profile.  ``steer_rate`` is the one quantity the project's speed
profile does not cap (SPEC §10), so it is the one that most often rejects a case.
"""

from __future__ import annotations

import numpy as np

from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.stress.measures import (
    continuous_modules,
    increments,
    steering_rates,
    world_velocity_increments,
)

REFERENCE_QUANTITIES = ("body_speed", "yaw_rate", "wheel_speed", "body_accel", "yaw_accel",
                        "wheel_accel", "steer_rate")
"""Quantities :func:`reference_ratios` measures."""

DEFAULT_TOLERANCE = 0.02
"""Relative slack on the allowed fractions: the speed profile holds its acceleration
limits to first order in its grid spacing, and a reference at 80.5 % of a limit still
leaves the tracker its room."""


def allowed_fractions(params: RobotParams) -> dict[str, float]:
    """The fraction of each limit a reference may use (see the module docstring)."""
    f = params.limits.reference_fraction
    return {q: (1.0 if q == "body_speed" else f) for q in REFERENCE_QUANTITIES}


def reference_ratios(params: RobotParams, traj: Trajectory) -> dict[str, float]:
    """Largest value of each quantity divided by the robot's limit (1 = at the limit)."""
    lim = params.limits
    dt = traj.dt
    u = np.asarray(traj.controls, dtype=float)
    th = np.asarray(traj.states[:, 2], dtype=float)
    rest = np.zeros(3)
    speeds, angles, moving = continuous_modules(params, u)
    n = params.n_modules
    values = {
        "body_speed": np.hypot(u[:, 0], u[:, 1]) / lim.max_body_speed,
        "yaw_rate": np.abs(u[:, 2]) / lim.max_yaw_rate,
        "wheel_speed": np.abs(speeds) / lim.max_wheel_speed,
        "body_accel": world_velocity_increments(th, u, float(th[0]), rest)
        / (lim.max_body_accel * dt),
        "yaw_accel": np.abs(increments(u[:, 2], 0.0)) / (lim.max_yaw_accel * dt),
        "wheel_accel": np.abs(increments(speeds, np.zeros(n))) / (lim.max_wheel_accel * dt),
        "steer_rate": steering_rates(angles, moving, dt) / lim.max_steer_rate,
    }
    return {q: float(np.max(values[q])) for q in REFERENCE_QUANTITIES}


def reference_violations(params: RobotParams, traj: Trajectory,
                         tolerance: float = DEFAULT_TOLERANCE) -> list[str]:
    """One line per quantity above its allowed fraction of the limit (empty: feasible)."""
    return ratio_violations(reference_ratios(params, traj), params, tolerance)


def ratio_violations(ratios: dict[str, float], params: RobotParams,
                     tolerance: float = DEFAULT_TOLERANCE) -> list[str]:
    """The violations in ratios measured by :func:`reference_ratios`."""
    out = []
    for q, allowed in allowed_fractions(params).items():
        r = ratios[q]
        if not (np.isfinite(r) and r <= allowed * (1.0 + tolerance)):
            out.append(f"{q}: {100 * r:.1f} % of the limit, allowed {100 * allowed:.0f} %")
    return out
