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

    def reset(self, rng: np.random.Generator) -> None:
        """Start over (next measurement is a pose update) drawing from ``rng``."""
        self._rng = rng
        self._next_sample = 0

    def measure(self, time: float, pose: Pose, twist: BodyTwist, modules: ModuleStates
                ) -> Observation:
        """The observation at ``time`` [s] of the true ``pose``, ``twist`` and ``modules``."""
        c = self.config
        # Draw everything every period so that the noise sequence does not depend on
        # which updates were delivered.
        n_pose = self._rng.standard_normal(3)
        drop = self._rng.random()
        n_gyro = self._rng.standard_normal()
        n_enc = self._rng.standard_normal((2, self.n_modules))

        measured: Pose | None = None
        # Pose samples fall on a grid n / rate; one per control period at most.
        if time * c.pose_rate_hz + 1e-9 >= self._next_sample:
            self._next_sample = math.floor(time * c.pose_rate_hz + 1e-9) + 1
            if drop >= c.pose_dropout_prob:
                noisy = (pose.as_array() + np.asarray(c.pose_bias)
                         + np.asarray(c.pose_noise_std) * n_pose)
                measured = Pose.from_array(noisy)
        yaw_rate = twist.omega + c.yaw_rate_bias + c.yaw_rate_noise_std * n_gyro
        enc = ModuleStates(
            speeds=modules.speeds + c.encoder_speed_noise_std * n_enc[0],
            angles=modules.angles + c.encoder_angle_noise_std * n_enc[1],
        )
        return Observation(time=time, pose=measured, yaw_rate=float(yaw_rate), modules=enc)
