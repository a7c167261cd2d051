"""The quantities the stress checks measure, as pure functions of logged arrays.

Shared by the reference checks (:mod:`~triswerve.stress.feasibility`) and the run checks
(:mod:`~triswerve.stress.checks`), so a reference and the commands that track it are
measured the same way.  Nothing here reads the tracker's own bookkeeping (guard flags,
solver status, health): only poses, twists and set points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from triswerve.geometry import body_to_world
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

REST_SPEED = 1e-3
"""A module slower than this [m/s] is at rest: its direction is noise, not a command (the
module commander's own ``rest_speed``; a trajectory's last twist, the end slope of its
spline, is often 1e-6 m/s in an arbitrary direction)."""


def increments(values: ArrayLike, first: ArrayLike) -> FloatArray:
    """Step-to-step changes of ``values`` (K, ...), the first one from ``first`` (...)."""
    a = np.asarray(values, dtype=float)
    prev = np.concatenate([np.asarray(first, dtype=float)[None], a[:-1]], axis=0)
    return a - prev


def world_velocity_increments(theta: ArrayLike, twists: ArrayLike, theta0: float,
                              twist0: ArrayLike) -> FloatArray:
    """|R(θ_k) v_k − R(θ_{k−1}) v_{k−1}|: change of the translational velocity in {W}
    from one step to the next [m/s], shape (K,).

    The norm, not per axis: the robot's acceleration limit is a traction limit, and
    world axes are arbitrary.  Step 0 is measured from ``(theta0, twist0)`` (the state
    before the first command).
    """
    w = body_to_world(np.asarray(theta, dtype=float), np.asarray(twists, dtype=float))[:, :2]
    w0 = body_to_world(float(theta0), np.asarray(twist0, dtype=float))[:2]
    d = increments(w, w0)
    return np.hypot(d[:, 0], d[:, 1])


def continuous_modules(params: RobotParams, twists: ArrayLike, rest_speed: float = REST_SPEED
                       ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Module set points that realise ``twists`` (K, 3) with no angle jump.

    Each module takes δ or δ + π (speed negated), whichever is nearer its previous
    angle, and holds its angle at rest, as a swerve module does; so a wheel passing
    through zero speed reverses its speed instead of flipping its steering.

    Returns
    -------
    speeds : array (K, N)
        Signed wheel speeds [m/s].
    angles : array (K, N)
        Continuous steering angles [rad] (the first moving angle in (-π/2, π/2]).
    moving : bool array (K, N)
        Where the module's speed is at least ``rest_speed``.
    """
    raw_v, raw_a = inverse_kinematics_many(params, np.asarray(twists, dtype=float))
    moving = raw_v >= rest_speed
    k, n = raw_v.shape
    speeds = np.zeros((k, n))
    angles = np.zeros((k, n))
    prev = np.zeros(n)
    for i in range(k):
        d = np.remainder(raw_a[i] - prev + np.pi, 2.0 * np.pi) - np.pi
        flip = np.abs(d) > 0.5 * np.pi
        a = prev + d - flip * np.copysign(np.pi, d)
        prev = np.where(moving[i], a, prev)
        angles[i] = prev
        speeds[i] = np.where(moving[i], np.where(flip, -raw_v[i], raw_v[i]), 0.0)
    return speeds, angles, moving


def steering_rates(angles: ArrayLike, moving: np.ndarray, dt: float) -> FloatArray:
    """Steering rate each module needs [rad/s], shape (K, N) (0 where at rest).

    Between two moving samples separated by a rest the module may turn during the whole
    rest, so the change is divided by the time since it last moved.
    """
    a = np.asarray(angles, dtype=float)
    rates = np.zeros_like(a)
    for j in range(a.shape[1]):
        idx = np.flatnonzero(moving[:, j])
        if idx.size > 1:
            rates[idx[1:], j] = np.abs(np.diff(a[idx, j])) / (np.diff(idx) * dt)
    return rates


def path_errors(points: ArrayLike, path: ArrayLike, chunk: int = 256) -> FloatArray:
    """Signed distance from each point to a polyline [m], positive to its left.

    Parameters
    ----------
    points : array (K, 2)
        Robot positions in {W} [m].
    path : array (M, 2)
        The reference path's vertices in travel order [m]; repeated vertices are fine.

    The nearest point over the whole polyline (the definition of lateral error), by
    brute force over segments in chunks of ``chunk`` points: an oracle, not a fast path.
    """
    p = np.asarray(points, dtype=float)
    v = np.asarray(path, dtype=float)
    if len(v) == 1:
        return np.hypot(*(p - v[0]).T)
    a, b = v[:-1], v[1:]
    seg = b - a
    len2 = np.maximum(np.sum(seg**2, axis=1), 1e-300)
    out = np.empty(len(p))
    for lo in range(0, len(p), chunk):
        q = p[lo:lo + chunk, None, :] - a[None, :, :]
        u = np.clip(np.einsum("kmi,mi->km", q, seg) / len2, 0.0, 1.0)
        r = q - u[..., None] * seg[None]
        d2 = np.sum(r**2, axis=2)
        best = np.argmin(d2, axis=1)
        rows = np.arange(len(best))
        s = seg[best]
        rb = r[rows, best]
        # Left of travel: cross(segment, point - nearest) > 0.  A zero-length segment
        # has no direction: its distance counts, unsigned (positive).
        cross = s[:, 0] * rb[:, 1] - s[:, 1] * rb[:, 0]
        sign = np.where(cross < 0.0, -1.0, 1.0)
        out[lo:lo + chunk] = sign * np.sqrt(d2[rows, best])
    return out
