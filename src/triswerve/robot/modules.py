"""Module command logic: from a body twist to per-module setpoints a real swerve accepts.

What swerve users expect (WPILib's SwerveModuleState being the reference): each module
takes the nearer of delta and delta + pi (with the speed negated), so no module turns more
than 90 degrees; a module at rest keeps its angle instead of spinning to atan2(0, 0);
steering is rate limited; when any wheel would exceed its speed limit all wheel speeds are
scaled together, which scales the twist and keeps its direction; optionally each wheel's
speed is scaled by the cosine of its steering error while it turns, so a module pointing
the wrong way does not push the robot sideways.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import ConfigError
from triswerve.geometry import wrap_angle_scalar
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, BodyTwist, ControlCommand, FloatArray, ModuleStates

_HALF_PI = 0.5 * math.pi


def optimize_modules(
    speeds: ArrayLike, angles: ArrayLike, current_angles: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Pick delta or delta + pi (speed negated), whichever is nearer the current angle.

    Returns speeds and *continuous* angles: each output angle is within pi/2 of the
    corresponding current angle (no wrap jump), and the module's ground velocity
    ``speed * (cos, sin)(angle)`` is unchanged.
    """
    v = np.asarray(speeds, dtype=float)
    cur = np.asarray(current_angles, dtype=float)
    # Wrap to [-pi, pi): the (-pi, pi] convention does not matter here, since both ends
    # flip to the same angle.  Written without np.where: this runs every control period.
    d = np.remainder(np.asarray(angles, dtype=float) - cur + np.pi, 2.0 * np.pi) - np.pi
    flip = np.abs(d) > np.pi / 2
    sign = 1.0 - 2.0 * flip
    return v * sign, cur + d - flip * np.copysign(np.pi, d)


def desaturate_speeds(speeds: ArrayLike, max_speed: float) -> tuple[FloatArray, float]:
    """Scale all wheel speeds by one factor so that none exceeds ``max_speed`` [m/s].

    Returns the scaled speeds and the factor (1.0 when nothing was saturated).  Because
    inverse kinematics is linear in the twist, this scales the twist by the same factor.
    """
    v = np.asarray(speeds, dtype=float)
    peak = float(np.max(np.abs(v))) if v.size else 0.0
    factor = max_speed / peak if peak > max_speed else 1.0
    return v * factor, factor


def desaturate_twists(params: RobotParams, twists: ArrayLike) -> FloatArray:
    """Vectorised: scale each twist (..., 3) so that every wheel speed <= max_wheel_speed."""
    u = np.asarray(twists, dtype=float)
    speeds, _ = inverse_kinematics_many(params, u)
    peak = np.max(speeds, axis=-1, keepdims=True)
    lim = params.limits.max_wheel_speed
    return u * np.where(peak > lim, lim / np.maximum(peak, 1e-300), 1.0)


def rate_limit_angles(
    target: ArrayLike, current: ArrayLike, max_rate: float, dt: float
) -> FloatArray:
    """Move each steering angle toward its target by at most ``max_rate * dt`` [rad]."""
    cur = np.asarray(current, dtype=float)
    step = max_rate * dt
    return cur + np.clip(np.asarray(target, dtype=float) - cur, -step, step)


@dataclass(frozen=True)
class ModuleCommandConfig:
    """Switches and thresholds of the module logic."""

    rest_speed: float = 1e-3
    """Wheel speed below which a module holds its current steering angle [m/s]."""
    rate_limit: bool = True
    """Limit steering to ``limits.max_steer_rate`` and each wheel speed's change to
    ``limits.max_wheel_accel`` (per period)."""
    cosine_scaling: bool = False
    """Scale each wheel speed by cos(steering error) while it turns (WPILib's option);
    off by default because it makes the realised twist differ from the MPC's model."""

    def __post_init__(self) -> None:
        if not (self.rest_speed >= 0.0 and np.isfinite(self.rest_speed)):
            raise ConfigError(
                f"ModuleCommandConfig.rest_speed: expected a finite number >= 0, got "
                f"{self.rest_speed!r}"
            )


class ModuleCommander:
    """Stateful module logic: remembers the last steering setpoints between periods."""

    def __init__(
        self, params: RobotParams, config: ModuleCommandConfig | None = None, dt: float = DEFAULT_DT
    ) -> None:
        self.params = params
        self.config = config or ModuleCommandConfig()
        self.dt = float(dt)
        self._angles = np.zeros(params.n_modules)
        self._speeds = [0.0] * params.n_modules
        self.last_scale = 1.0
        """The desaturation factor of the last command (1.0: no wheel was over its limit)."""
        self.limited = False
        """True when the last command was changed by a limit: desaturation, the steering
        rate limit or the wheel-acceleration limit (a tracker that respects the limits
        itself never triggers them; this is the safety net's activation flag)."""
        # Plain-float copies for the per-period arithmetic of command().
        self._positions = [(float(x), float(y)) for x, y in params.module_positions]
        self._max_speed = float(params.limits.max_wheel_speed)
        self._max_steer_rate = float(params.limits.max_steer_rate)
        self._max_accel = float(params.limits.max_wheel_accel)

    @property
    def angles(self) -> FloatArray:
        """Steering setpoints of the last command [rad], continuous."""
        return self._angles.copy()

    def reset(self, angles: ArrayLike | None = None, speeds: ArrayLike | None = None) -> None:
        """Forget history; start from ``angles`` (default: all modules at 0 rad) and wheel
        speeds ``speeds`` (default: at rest)."""
        n = self.params.n_modules
        self._angles = np.zeros(n) if angles is None else np.asarray(angles, dtype=float).copy()
        if self._angles.shape != (n,):
            raise ConfigError(f"angles: expected shape ({n},), got {self._angles.shape}")
        sp = np.zeros(n) if speeds is None else np.asarray(speeds, dtype=float).reshape(-1)
        if sp.shape != (n,):
            raise ConfigError(f"speeds: expected shape ({n},), got {sp.shape}")
        self._speeds = sp.tolist()
        self.last_scale = 1.0
        self.limited = False

    def command(self, twist: BodyTwist | ArrayLike) -> ControlCommand:
        """Module setpoints for ``twist`` (body frame); updates the remembered angles.

        The same steps as :func:`optimize_modules`, the rest hold and
        :func:`rate_limit_angles`, written on plain floats module by module: this runs
        every control period, and for a few modules Python arithmetic is several times
        cheaper than the numpy calls.
        """
        if isinstance(twist, BodyTwist):
            vx, vy, om = twist.vx, twist.vy, twist.omega
        else:
            vx, vy, om = np.asarray(twist, dtype=float).reshape(3).tolist()
        # Inverse kinematics once (module i moves at (vx - om y_i, vy + om x_i)), then
        # desaturation scales speeds and twist by one factor (angles are unchanged by a
        # positive scale).
        wx = [vx - om * py for _, py in self._positions]
        wy = [vy + om * px for px, _ in self._positions]
        speeds = [math.hypot(x, y) for x, y in zip(wx, wy, strict=True)]
        peak = max(speeds)
        self.last_scale = 1.0
        limited = False
        if peak > self._max_speed:
            limited = True
            self.last_scale = f = self._max_speed / peak
            vx, vy, om = vx * f, vy * f, om * f
            speeds = [v * f for v in speeds]
        cfg = self.config
        rest, cosine, limit = cfg.rest_speed, cfg.cosine_scaling, cfg.rate_limit
        step = self._max_steer_rate * self.dt
        dv = self._max_accel * self.dt
        out_v: list[float] = []
        out_a: list[float] = []
        for v, x, y, c, vp in zip(speeds, wx, wy, self._angles.tolist(), self._speeds,
                                  strict=True):
            # Nearer of delta and delta + pi (optimize_modules).
            d = wrap_angle_scalar(math.atan2(y, x) - c)
            if abs(d) > _HALF_PI:
                v, a = -v, c + d - math.copysign(math.pi, d)
            else:
                a = c + d
            if abs(v) < rest:
                a = c  # at rest: hold the angle
            if cosine:
                v *= math.cos(a - c)
            if limit:
                if abs(a - c) > step * (1.0 + 1e-9):
                    limited = True
                a = c + min(max(a - c, -step), step)
                # The wheel's speed set point changes by at most the acceleration limit
                # (a flip or a tracker that ignored the limit would jump it).
                if abs(v - vp) > dv * (1.0 + 1e-9):
                    limited = True
                    v = vp + min(max(v - vp, -dv), dv)
            out_v.append(v)
            out_a.append(a)
        angles = np.array(out_a)
        self._angles = angles
        self._speeds = out_v
        self.limited = limited
        return ControlCommand(twist=BodyTwist(vx, vy, om),
                              modules=ModuleStates.wrap(np.array(out_v), angles))
