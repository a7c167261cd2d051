"""Sensor models: what the controller may see of the simulated robot.

A pose sensor (odometry module / localisation) at ``pose_rate_hz`` with Gaussian noise
and bias in {W}, a gyro (yaw rate) with noise and bias, and module encoders (wheel
ground speed, steering angle) with noise.  Every random number comes from the plant's
generator, drawn in a fixed order each period, so one seed gives one run.
"""

from __future__ import annotations

import math

import numpy as np

from triswerve.sim.base import Observation
from triswerve.sim.config import SensorConfig
from triswerve.types import BodyTwist, ModuleStates, Pose


class SensorSuite:
    """Turns ground truth into an :class:`~triswerve.sim.base.Observation`.

    Parameters
    ----------
    config : SensorConfig
        Noise, bias, rate and dropout settings.
    n_modules : int
        Number of wheel modules N (encoder readings have shape (N,)).
    """

    def __init__(self, config: SensorConfig, n_modules: int) -> None:
        self.config = config
        self.n_modules = n_modules
        self._rng = np.random.default_rng(0)
        self._next_sample = 0
        # Plain floats for the per-period arithmetic (numpy scalars cost more).
        self._pose_bias = tuple(float(v) for v in config.pose_bias)
        self._pose_std = tuple(float(v) for v in config.pose_noise_std)

    def reset(self, rng: np.random.Generator) -> None:
        """Start over (next measurement is a pose update) drawing from ``rng``."""
        self._rng = rng
        self._next_sample = 0

    def measure(self, time: float, pose: Pose, twist: BodyTwist, modules: ModuleStates
                ) -> Observation:
        """The observation at ``time`` [s] of the true ``pose``, ``twist`` and ``modules``."""
        c = self.config
        n = self.n_modules
        rng = self._rng
        # Draw everything every period so that the noise sequence does not depend on
        # which updates were delivered.  Order: pose (3), dropout, gyro, encoder speeds
        # (N), encoder angles (N); the last three come from one call (the generator's
        # normals are the same drawn one by one or together).
        nx, ny, nth = rng.standard_normal(3).tolist()
        drop = rng.random()
        rest = rng.standard_normal(1 + 2 * n)

        measured: Pose | None = None
        # Pose samples fall on a grid n / rate; one per control period at most.
        if time * c.pose_rate_hz + 1e-9 >= self._next_sample:
            self._next_sample = math.floor(time * c.pose_rate_hz + 1e-9) + 1
            if drop >= c.pose_dropout_prob:
                (bx, by, bth), (sx, sy, sth) = self._pose_bias, self._pose_std
                measured = Pose(pose.x + bx + sx * nx, pose.y + by + sy * ny,
                                pose.theta + bth + sth * nth)
        yaw_rate = twist.omega + c.yaw_rate_bias + c.yaw_rate_noise_std * float(rest[0])
        enc = ModuleStates.wrap(
            modules.speeds + c.encoder_speed_noise_std * rest[1:n + 1],
            modules.angles + c.encoder_angle_noise_std * rest[n + 1:],
        )
        return Observation(time=time, pose=measured, yaw_rate=yaw_rate, modules=enc)
