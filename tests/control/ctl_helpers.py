"""Helpers of the control tests: tiny reference trajectories and a kinematic loop
built only from :mod:`triswerve.geometry` (independent of the reference and sim packages).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from triswerve.geometry import se2_exp_step, se2_log_step
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray, Pose, SolveInfo

DT = 0.01


def trajectory_from_poses(states: FloatArray, kappa: FloatArray, name: str,
                          dt: float = DT) -> Trajectory:
    """A Trajectory whose controls take each pose exactly to the next (SE(2) log)."""
    states = np.asarray(states, dtype=float)
    controls = np.zeros_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    controls[-1] = controls[-2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(states[:, :2], axis=0).T))])
    return Trajectory(t=np.arange(len(states)) * dt, states=states, controls=controls,
                      kappa=np.asarray(kappa, dtype=float), s=s, dt=dt, name=name)


def straight(length: float = 3.0, speed: float = 1.0, heading: float = 0.0,
             dt: float = DT) -> Trajectory:
    """Constant speed along world x, robot heading ``heading`` (holonomic)."""
    n = round(length / speed / dt) + 1
    t = np.arange(n) * dt
    states = np.stack([speed * t, np.zeros(n), np.full(n, heading)], axis=1)
    return trajectory_from_poses(states, np.zeros(n), "straight", dt)


def circle(radius: float = 1.0, speed: float = 0.8, turns: float = 1.0,
           dt: float = DT) -> Trajectory:
    """Counter-clockwise circle through the origin, tangent heading."""
    w = speed / radius
    n = round(turns * 2 * np.pi / w / dt) + 1
    phi = np.arange(n) * dt * w
    states = np.stack([radius * np.sin(phi), radius * (1 - np.cos(phi)), phi], axis=1)
    return trajectory_from_poses(states, np.full(n, 1.0 / radius), "circle", dt)


def straight_then_arc(speed: float = 0.8, radius: float = 0.4, dt: float = DT) -> Trajectory:
    """1.5 m straight, a 180-degree arc of ``radius``, 1.5 m straight back."""
    ds = speed * dt
    pts: list[list[float]] = []
    kap: list[float] = []
    n1 = int(1.5 / ds)
    for i in range(n1):
        pts.append([i * ds, 0.0, 0.0])
        kap.append(0.0)
    x0 = n1 * ds
    na = int(np.pi * radius / ds)
    for i in range(na):
        phi = i * ds / radius
        pts.append([x0 + radius * np.sin(phi), radius * (1 - np.cos(phi)), phi])
        kap.append(1.0 / radius)
    for i in range(n1):
        pts.append([x0 - i * ds, 2 * radius, np.pi])
        kap.append(0.0)
    return trajectory_from_poses(np.array(pts), np.array(kap), "hairpin", dt)


Stepper = Callable[[int, Pose], tuple[np.ndarray, SolveInfo]]


def run_loop(tracker, traj: Trajectory, start: Pose, steps: int | None = None,
             noise: float = 0.0, seed: int = 0, lag: float = 0.0,
             realised: Callable | None = None, initial: dict | None = None,
             wrap_heading: bool = False):
    """Closed loop: exact SE(2) integration of the command's twist, optional pose noise
    [m, rad std] and a first-order twist lag [s]; ``initial`` holds extra ``reset``
    keywords; ``wrap_heading`` feeds the measured heading wrapped to (-pi, pi].
    Returns (poses, twists, infos)."""
    rng = np.random.default_rng(seed)
    if initial:
        tracker.reset(traj, start, **initial)
    else:
        tracker.reset(traj, start)
    x = start.as_array()
    actual = np.zeros(3)
    poses, twists, infos = [x.copy()], [], []
    n = steps if steps is not None else len(traj) - 1
    for k in range(n):
        meas = x + noise * rng.standard_normal(3)
        if wrap_heading:  # what a real localiser reports: theta in (-pi, pi]
            meas[2] = (meas[2] + np.pi) % (2 * np.pi) - np.pi
        cmd, info = tracker.compute(k, Pose.from_array(meas))
        u = cmd.twist.as_array() if realised is None else realised(cmd)
        if lag > 0:
            actual = actual + (u - actual) * (1 - np.exp(-traj.dt / lag))
        else:
            actual = u
        x = se2_exp_step(x, actual, traj.dt)
        poses.append(x.copy())
        twists.append(u)
        infos.append(info)
    return np.array(poses), np.array(twists), infos


def builtin(name: str, speed: float | None = None) -> Trajectory:
    """A built-in reference trajectory of the paper robot."""
    from triswerve.reference import load_trajectory

    return load_trajectory(name, RobotParams.paper(), speed=speed, dt=DT)
