"""Swerve kinematics for N modules: inverse, least-squares forward, and Jacobians.

Module i at r_i in {B} moves at (vx - omega * r_iy, vy + omega * r_ix); its steering
angle is the direction of that velocity and its signed wheel speed its norm.  Forward
kinematics is the least-squares inverse of that 2N x 3 map (SPEC §2); for the symmetric
3-module robot it equals the paper's Eq. (13).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from operator import mul

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, FloatArray, ModuleStates


@dataclass(frozen=True)
class ForwardResult:
    """Forward kinematics with the fit's quality."""

    twist: BodyTwist
    """Least-squares body twist."""
    residual: float
    """RMS disagreement of the modules with that twist [m/s]: 0 for consistent wheels,
    large when wheels fight or slip."""


def module_velocities(params: RobotParams, twists: ArrayLike) -> FloatArray:
    """Module ground velocities in {B} for body twists (..., 3), shape (..., N, 2)."""
    u = np.asarray(twists, dtype=float)
    w = u @ params.module_matrix.T
    return w.reshape(*u.shape[:-1], params.n_modules, 2)


def inverse_kinematics_many(
    params: RobotParams, twists: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Vectorised inverse kinematics.

    Parameters
    ----------
    twists : array (..., 3)
        Body twists ``[vx, vy, omega]``.

    Returns
    -------
    speeds, angles : arrays (..., N)
        Non-negative wheel speeds [m/s] and steering angles in (-pi, pi] [rad].
        A module at rest gets angle 0; use :mod:`triswerve.robot.modules` to hold the
        previous angle instead.
    """
    w = module_velocities(params, twists)
    return np.hypot(w[..., 0], w[..., 1]), np.arctan2(w[..., 1], w[..., 0])


def inverse_kinematics(params: RobotParams, twist: BodyTwist) -> ModuleStates:
    """Module speeds and steering angles that realise ``twist`` exactly."""
    speeds, angles = inverse_kinematics_many(params, twist.as_array())
    return ModuleStates(speeds=speeds, angles=angles)


def forward_kinematics_many(
    params: RobotParams, speeds: ArrayLike, angles: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Vectorised least-squares forward kinematics.

    Parameters
    ----------
    speeds, angles : arrays (..., N)
        Signed wheel speeds [m/s] and steering angles [rad].

    Returns
    -------
    twists : array (..., 3)
        Least-squares body twists.
    residuals : array (...)
        RMS module-velocity misfit per sample [m/s].
    """
    v = np.asarray(speeds, dtype=float)
    d = np.asarray(angles, dtype=float)
    w = np.stack([v * np.cos(d), v * np.sin(d)], axis=-1).reshape(*v.shape[:-1], -1)
    u = w @ params.module_pinv.T
    misfit = w - u @ params.module_matrix.T
    return u, np.sqrt(np.mean(misfit**2, axis=-1))


def fk_residual_scalar(pinv_rows: Sequence[Sequence[float]],
                       positions: Sequence[tuple[float, float]], w: Sequence[float]) -> float:
    """The residual of :func:`forward_kinematics_many` for one sample, on plain floats.

    For a plant's per-period read-out, where numpy's per-call cost exceeds the
    arithmetic (a property test keeps the two equal to round-off).

    Parameters
    ----------
    pinv_rows : 3 sequences of 2N floats
        The rows of ``params.module_pinv``.
    positions : N pairs of floats
        ``params.module_positions`` [m].
    w : 2N floats
        Stacked module velocities [v1x, v1y, v2x, ...] [m/s].

    Returns
    -------
    float
        RMS misfit of ``w`` against the least-squares rigid twist [m/s].
    """
    px, py, pw = pinv_rows
    vx, vy, om = sum(map(mul, px, w)), sum(map(mul, py, w)), sum(map(mul, pw, w))
    acc = 0.0
    it = iter(w)
    for (x, y), wx, wy in zip(positions, it, it, strict=True):
        ex, ey = wx - (vx - om * y), wy - (vy + om * x)
        acc += ex * ex + ey * ey
    return math.sqrt(acc / len(w))


def forward_kinematics(params: RobotParams, modules: ModuleStates) -> BodyTwist:
    """The body twist that best explains the module states (least squares).

    Use :func:`forward_kinematics_with_residual` to also get the fit's residual.
    """
    return forward_kinematics_with_residual(params, modules).twist


def forward_kinematics_with_residual(params: RobotParams, modules: ModuleStates) -> ForwardResult:
    """Forward kinematics with the RMS disagreement of the wheels [m/s]."""
    _check_n(params, modules)
    u, r = forward_kinematics_many(params, modules.speeds, modules.angles)
    return ForwardResult(twist=BodyTwist.from_array(u), residual=float(r))


def module_jacobian(params: RobotParams, speeds: ArrayLike, angles: ArrayLike) -> FloatArray:
    """d(twist)/d[v_1..v_N, delta_1..delta_N] of the forward kinematics, shape (3, 2N).

    Column i (speed of module i) is P @ e_i(cos d_i, sin d_i); column N + i (its steering
    angle) is P @ e_i(-v_i sin d_i, v_i cos d_i), with P the least-squares inverse.
    For the paper's robot the speed columns are (1/3)[cos d_i, sin d_i, S_i].
    """
    v = np.asarray(speeds, dtype=float)
    d = np.asarray(angles, dtype=float)
    p = params.module_pinv
    px, py = p[:, 0::2], p[:, 1::2]  # (3, N): effect of module i's x / y velocity
    c, s = np.cos(d), np.sin(d)
    return np.concatenate([px * c + py * s, (-px * s + py * c) * v], axis=1)


def compatibility_matrix(params: RobotParams) -> FloatArray:
    """C (2N, 2N) = I - A P: the part of the module velocities no rigid twist explains.

    Stacked module velocities w are rigid-body compatible iff C @ w = 0.
    """
    n2 = 2 * params.n_modules
    return np.eye(n2) - params.module_matrix @ params.module_pinv


def twist_jacobians(theta_ref: ArrayLike, twist_ref: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Continuous-time Jacobians of X_dot = R(theta) u at reference points (SPEC §4).

    Parameters
    ----------
    theta_ref : array (K,)
        Reference headings [rad].
    twist_ref : array (K, 3)
        Reference body twists.

    Returns
    -------
    A : array (K, 3, 3)
        d f / d X: only the theta column is non-zero,
        [-vx sin th - vy cos th, vx cos th - vy sin th, 0].
    B : array (K, 3, 3)
        d f / d u = R(theta).
    """
    th = np.atleast_1d(np.asarray(theta_ref, dtype=float))
    u = np.atleast_2d(np.asarray(twist_ref, dtype=float))
    c, s = np.cos(th), np.sin(th)
    k = th.shape[0]
    a = np.zeros((k, 3, 3))
    a[:, 0, 2] = -u[:, 0] * s - u[:, 1] * c
    a[:, 1, 2] = u[:, 0] * c - u[:, 1] * s
    b = np.zeros((k, 3, 3))
    b[:, 0, 0], b[:, 0, 1] = c, -s
    b[:, 1, 0], b[:, 1, 1] = s, c
    b[:, 2, 2] = 1.0
    return a, b


def _check_n(params: RobotParams, modules: ModuleStates) -> None:
    if modules.n != params.n_modules:
        raise ConfigError(
            f"ModuleStates has {modules.n} modules; robot '{params.name}' has {params.n_modules}"
        )
