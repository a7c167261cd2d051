"""Fixtures for the simulation tests: a simple tracker and hand-built trajectories.

The proportional tracker stands in for MPC where a test is about the plant or the
runner, not about the controller.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from triswerve.geometry import rotation, se2_log_step, wrap_angle
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams, load_robot
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose, SolveInfo


def trajectory_from_states(states: np.ndarray, dt: float = 0.01, name: str = "test") -> Trajectory:
    """A Trajectory whose controls take each state exactly to the next (se2_log_step)."""
    states = np.asarray(states, dtype=float)
    controls = np.zeros_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    seg = np.hypot(*np.diff(states[:, :2], axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    speed = np.hypot(controls[:, 0], controls[:, 1])
    kappa = np.where(speed > 1e-9, controls[:, 2] / np.maximum(speed, 1e-9), 0.0)
    t = np.arange(len(states)) * dt
    return Trajectory(t=t, states=states, controls=controls, kappa=kappa, s=s, dt=dt, name=name)


def circle_trajectory(radius: float = 1.0, speed: float = 0.5, turns: float = 1.0,
                      dt: float = 0.01) -> Trajectory:
    """Counter-clockwise circle from the origin heading +x, tangent heading, constant speed."""
    w = speed / radius
    n = round(turns * 2 * math.pi / w / dt) + 1
    a = w * np.arange(n) * dt
    st = np.stack([radius * np.sin(a), radius * (1 - np.cos(a)), a], axis=1)
    return trajectory_from_states(st, dt, "circle")


def figure_eight_trajectory(size: float = 1.0, period: float = 12.0,
                            dt: float = 0.01) -> Trajectory:
    """A smooth lemniscate (Gerono), heading along the velocity; it starts moving at t=0."""
    t = np.arange(round(period / dt) + 1) * dt
    a = 2 * math.pi * t / period
    x, y = size * np.sin(a), size * np.sin(a) * np.cos(a)
    dx, dy = np.cos(a), np.cos(2 * a)
    th = np.unwrap(np.arctan2(dy, dx))
    return trajectory_from_states(np.stack([x, y, th], axis=1), dt, "figure-eight")


class ProportionalTracker:
    """Feedforward of the reference twist plus proportional feedback on the pose error.

    World-frame velocity = R(theta_r) u_r + kp (p_r - p); yaw rate = omega_r + kth *
    wrap(theta_r - theta).  Modules by inverse kinematics, holding the angle at rest.
    """

    def __init__(self, params: RobotParams, kp: float = 5.0, kth: float = 5.0) -> None:
        self.params, self.kp, self.kth = params, kp, kth
        self._traj: Trajectory | None = None
        self._angles = np.zeros(params.n_modules)

    def reset(self, trajectory: Trajectory, initial_pose: Pose) -> None:
        self._traj = trajectory
        self._angles = np.zeros(self.params.n_modules)

    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        assert self._traj is not None
        ref = self._traj.states[k]
        ur = self._traj.controls[k]
        vw = rotation(ref[2]) @ ur[:2] + self.kp * (ref[:2] - [pose.x, pose.y])
        vb = rotation(pose.theta).T @ vw
        om = ur[2] + self.kth * float(wrap_angle(ref[2] - pose.theta))
        u = np.array([vb[0], vb[1], om])
        sp, an = inverse_kinematics_many(self.params, u)
        an = np.where(sp > 1e-6, an, self._angles)
        self._angles = an
        cmd = ControlCommand(BodyTwist.from_array(u), ModuleStates(sp, an))
        return cmd, SolveInfo(status="optimal", horizon=1, control_horizon=1,
                              compute_time_s=1e-6)


@pytest.fixture
def paper() -> RobotParams:
    return load_robot("paper")


@pytest.fixture
def make_tracker() -> Callable[..., ProportionalTracker]:
    return ProportionalTracker


@pytest.fixture
def circle() -> Callable[..., Trajectory]:
    return circle_trajectory


@pytest.fixture
def figure_eight() -> Callable[..., Trajectory]:
    return figure_eight_trajectory


@pytest.fixture
def from_states() -> Callable[..., Trajectory]:
    return trajectory_from_states
