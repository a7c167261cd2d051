"""SE(2) and angle helpers (pure, vectorised functions)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from triswerve.types import FloatArray


def wrap_angle(a: ArrayLike) -> FloatArray:
    """Wrap angles to (-pi, pi] [rad]."""
    a = np.asarray(a, dtype=float)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    # mod maps +pi to -pi; the convention here is (-pi, pi].
    return np.where(w == -np.pi, np.pi, w)


def wrap_angle_scalar(a: float) -> float:
    """:func:`wrap_angle` of one float in plain arithmetic, for per-period code where
    numpy's per-call cost dominates (the same operations; a property test checks them
    equal)."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return math.pi if w == -math.pi else w


def rotation(theta: ArrayLike) -> FloatArray:
    """Rotation matrices R(theta) mapping {B} to {W}, shape (..., 2, 2)."""
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _sinc_terms(w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(sin w / w, (1 - cos w) / w), with Taylor series near w = 0."""
    small = np.abs(w) < 1e-6
    ws = np.where(small, 1.0, w)
    a = np.where(small, 1.0 - w**2 / 6.0, np.sin(ws) / ws)
    b = np.where(small, w / 2.0 - w**3 / 24.0, (1.0 - np.cos(ws)) / ws)
    return a, b


def se2_exp_step(poses: ArrayLike, twists: ArrayLike, dt: float) -> FloatArray:
    """Integrate constant body twists exactly over ``dt``.

    Parameters
    ----------
    poses : array (..., 3)
        Start poses ``[x, y, theta]`` in {W}.
    twists : array (..., 3)
        Body twists ``[vx, vy, omega]`` held constant for ``dt``.
    dt : float
        Duration [s].

    Returns
    -------
    array (..., 3)
        End poses; theta is not wrapped, so that headings stay continuous.
    """
    p = np.asarray(poses, dtype=float)
    u = np.asarray(twists, dtype=float)
    th = p[..., 2]
    dx, dy, dth = u[..., 0] * dt, u[..., 1] * dt, u[..., 2] * dt
    a, b = _sinc_terms(dth)
    # Displacement in the start body frame, then rotated into {W}.
    lx = a * dx - b * dy
    ly = b * dx + a * dy
    c, s = np.cos(th), np.sin(th)
    return np.stack([p[..., 0] + c * lx - s * ly, p[..., 1] + s * lx + c * ly, th + dth], -1)



def se2_exp_step_scalar(x: float, y: float, th: float, vx: float, vy: float, om: float,
                        dt: float) -> tuple[float, float, float]:
    """:func:`se2_exp_step` of one pose on plain floats: the same formulas without numpy's
    per-call cost, for the plants' per-substep integration (a property test keeps the two
    equal to round-off)."""
    dx, dy, dth = vx * dt, vy * dt, om * dt
    if abs(dth) < 1e-6:
        a, b = 1.0 - dth * dth / 6.0, dth / 2.0 - dth**3 / 24.0
    else:
        a, b = math.sin(dth) / dth, (1.0 - math.cos(dth)) / dth
    lx, ly = a * dx - b * dy, b * dx + a * dy
    c, s = math.cos(th), math.sin(th)
    return x + c * lx - s * ly, y + s * lx + c * ly, th + dth


def se2_log_step(start: ArrayLike, end: ArrayLike, dt: float) -> FloatArray:
    """The constant body twist that takes ``start`` to ``end`` in ``dt`` (inverse of
    :func:`se2_exp_step`).  The heading change is taken as ``end - start`` unwrapped,
    so pass continuous headings.
    """
    p0 = np.asarray(start, dtype=float)
    p1 = np.asarray(end, dtype=float)
    th = p0[..., 2]
    c, s = np.cos(th), np.sin(th)
    gx, gy = p1[..., 0] - p0[..., 0], p1[..., 1] - p0[..., 1]
    lx = c * gx + s * gy
    ly = -s * gx + c * gy
    dth = p1[..., 2] - p0[..., 2]
    a, b = _sinc_terms(dth)
    det = a * a + b * b
    dx = (a * lx + b * ly) / det
    dy = (-b * lx + a * ly) / det
    return np.stack([dx / dt, dy / dt, dth / dt], -1)


def turn_xy(u: FloatArray, angle: float) -> FloatArray:
    """A copy of the vector ``u`` (m >= 2,) with its first two components turned by
    ``angle`` [rad] counter-clockwise, the rest unchanged.

    The single-vector form of :func:`body_to_world` (``turn_xy(u, theta)``) and
    :func:`world_to_body` (``turn_xy(v, -theta)``) in plain float arithmetic, for the
    controllers' per-period paths, where numpy's per-call cost is most of the work.
    """
    c, s = math.cos(angle), math.sin(angle)
    x, y = float(u[0]), float(u[1])
    out = np.array(u, dtype=float, copy=True)
    out[0], out[1] = c * x - s * y, s * x + c * y
    return out


def body_to_world(theta: ArrayLike, twist: ArrayLike) -> FloatArray:
    """World-frame velocity ``[xdot, ydot, thetadot] = R(theta) u``, shape (..., 3)."""
    th = np.asarray(theta, dtype=float)
    u = np.asarray(twist, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * u[..., 0] - s * u[..., 1], s * u[..., 0] + c * u[..., 1], u[..., 2]], -1)


def world_to_body(theta: ArrayLike, velocity: ArrayLike) -> FloatArray:
    """Body twist from a world-frame velocity ``[xdot, ydot, thetadot]``."""
    th = np.asarray(theta, dtype=float)
    v = np.asarray(velocity, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def transform_points(points: ArrayLike, pose: ArrayLike) -> FloatArray:
    """Map body-frame points (M, 2) to {W} for one pose (3,) or many poses (K, 3).

    Returns shape (M, 2) for one pose, (K, M, 2) for many.
    """
    pts = np.asarray(points, dtype=float)
    p = np.asarray(pose, dtype=float)
    R = rotation(p[..., 2])
    out = np.einsum("...ij,mj->...mi", R, pts)
    return out + p[..., None, :2]


def yaw_from_quaternion(qx: ArrayLike, qy: ArrayLike, qz: ArrayLike, qw: ArrayLike) -> FloatArray:
    """Yaw [rad] of unit quaternions (x, y, z, w order as in ROS and TUM; z-y-x Euler).

    Unnormalised quaternions give the same yaw (the ratio cancels)."""
    x, y, z, w = (np.asarray(v, dtype=float) for v in (qx, qy, qz, qw))
    return np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def yaw_from_unit_quaternion_scalar(qx: float, qy: float, qz: float, qw: float) -> float:
    """:func:`yaw_from_quaternion` of one *unit* quaternion on plain floats, for the
    MuJoCo plant's per-step pose read-out.  The cosine term is written
    ``1 - 2 (qy^2 + qz^2)``, equal to ``qw^2 + qx^2 - qy^2 - qz^2`` when the norm is 1
    (a property test keeps the two equal to round-off); unlike the vectorised one it is
    wrong for unnormalised quaternions."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def quaternion_from_yaw(theta: ArrayLike) -> FloatArray:
    """Unit quaternions [qx, qy, qz, qw] of rotations by ``theta`` [rad] about z, (..., 4)."""
    half = 0.5 * np.asarray(theta, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([zero, zero, np.sin(half), np.cos(half)], axis=-1)
