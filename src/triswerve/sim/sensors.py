"""Sensor models: what the controller may see of the simulated robot.

A pose sensor (odometry module / localisation) at ``pose_rate_hz`` with Gaussian noise
and bias in {W}, a gyro (yaw rate) with noise and bias, and module encoders (wheel
ground speed, steering angle) with noise.  Every random number comes from the plant's
generator, drawn in a fixed order each period, so one seed gives one run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from triswerve.sim.base import Observation
from triswerve.sim.config import SensorConfig
from triswerve.types import BodyTwist, ModuleStates, Pose

NOISE_BATCH = 64
"""Periods of noise a suite that owns its generator draws at a time."""


class SensorSuite:
    """Turns ground truth into an :class:`~triswerve.sim.base.Observation`.

    Parameters
    ----------
    config : SensorConfig
        Noise, bias, rate and dropout settings.
    n_modules : int
        Number of wheel modules N (encoder readings have shape (N,)).
    own_rng : bool
        The generators given to :meth:`reset` feed nothing but this suite (true of the
        built-in plants').  The suite then draws ``NOISE_BATCH`` periods of noise at a
        time — the same calls on the generator in the same order, so the same numbers,
        with the generator's per-call cost paid in a tight loop instead of once per
        period between a tracker's steps — and nothing at all for noise-free sensors
        (truth + bias + 0 * noise is truth + bias).  A ``reset`` with the same generator
        rewinds it to just after the periods measured, so a run that keeps the generator
        continues as if drawn period by period.  Leave it false when the generator is
        shared: others would see it run ahead.
    """

    def __init__(self, config: SensorConfig, n_modules: int, *, own_rng: bool = False) -> None:
        self.config = config
        self.n_modules = n_modules
        self._batch = NOISE_BATCH if own_rng else 1
        self._rng = np.random.default_rng(0)
        self._next_sample = 0
        self._noise: list[tuple[list[float], float, list[float]]] = []
        self._used = 0
        self._saved: Mapping[str, Any] = {}
        # Plain floats for the per-period arithmetic (numpy scalars cost more).
        self._pose_bias = tuple(float(v) for v in config.pose_bias)
        self._pose_std = tuple(float(v) for v in config.pose_noise_std)
        self._gyro = (float(config.yaw_rate_bias), float(config.yaw_rate_noise_std))
        self._enc_std = (float(config.encoder_speed_noise_std),
                         float(config.encoder_angle_noise_std))
        # Nothing random to draw (ideal sensors, perhaps biased): skip an own generator.
        self._noiseless = own_rng and (max(self._pose_std) == 0.0 and max(self._enc_std) == 0.0
                                       and self._gyro[1] == 0.0
                                       and config.pose_dropout_prob == 0.0)

    def reset(self, rng: np.random.Generator) -> None:
        """Start over (next measurement is a pose update) drawing from ``rng``."""
        if rng is self._rng:
            self._rewind()
        self._rng = rng
        self._next_sample = 0
        self._noise, self._used = [], 0

    def _draw(self, periods: int) -> list[tuple[list[float], float, list[float]]]:
        # Per period: pose (3), dropout, then gyro, encoder speeds (N) and encoder angles
        # (N) from one call (the generator's normals are the same drawn one by one or
        # together).
        normal, uniform, m = self._rng.standard_normal, self._rng.random, 1 + 2 * self.n_modules
        return [(normal(3).tolist(), uniform(), normal(m).tolist()) for _ in range(periods)]

    def _next_noise(self) -> tuple[list[float], float, list[float]]:
        if self._used == len(self._noise):
            if self._batch > 1:
                self._saved = self._rng.bit_generator.state
            self._noise, self._used = self._draw(self._batch), 0
        self._used += 1
        return self._noise[self._used - 1]

    def _rewind(self) -> None:
        """Put the generator where per-period drawing would have left it."""
        if self._used < len(self._noise):
            self._rng.bit_generator.state = self._saved
            self._draw(self._used)

    def measure(self, time: float, pose: Pose, twist: BodyTwist, modules: ModuleStates
                ) -> Observation:
        """The observation at ``time`` [s] of the true ``pose``, ``twist`` and ``modules``."""
        c = self.config
        n = self.n_modules
        # Draw everything every period so that the noise sequence does not depend on
        # which updates were delivered.
        if self._noiseless:
            (nx, ny, nth), drop, rest = (0.0, 0.0, 0.0), 0.0, [0.0] * (1 + 2 * n)
        else:
            (nx, ny, nth), drop, rest = self._next_noise()

        measured: Pose | None = None
        # Pose samples fall on a grid n / rate; one per control period at most.
        if time * c.pose_rate_hz + 1e-9 >= self._next_sample:
            self._next_sample = math.floor(time * c.pose_rate_hz + 1e-9) + 1
            if drop >= c.pose_dropout_prob:
                (bx, by, bth), (sx, sy, sth) = self._pose_bias, self._pose_std
                measured = Pose(pose.x + bx + sx * nx, pose.y + by + sy * ny,
                                pose.theta + bth + sth * nth)
        bias, std = self._gyro
        yaw_rate = twist.omega + bias + std * rest[0]
        # Truth + noise on plain floats, the same IEEE operations as numpy's elementwise
        # ones (bit-identical) without four numpy calls on arrays of N numbers.
        ss, sa = self._enc_std
        speeds, angles = modules.speeds.tolist(), modules.angles.tolist()
        enc = ModuleStates.wrap(
            np.array([v + ss * e for v, e in zip(speeds, rest[1:n + 1], strict=True)]),
            np.array([a + sa * e for a, e in zip(angles, rest[n + 1:], strict=True)]),
        )
        return Observation(time=time, pose=measured, yaw_rate=yaw_rate, modules=enc)
