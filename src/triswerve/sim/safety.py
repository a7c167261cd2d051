"""The drive firmware's safety watchdogs: settings (:class:`SafetyStop`, the run
config's ``[faults.safety]``) and the state machine (:class:`SafetyWatchdog`) that the
fault-injecting plant runs each period.

Not a fault itself: it is what a real robot does about one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import wrap_angle
from triswerve.robot.params import RobotParams
from triswerve.sim.base import PlantStep
from triswerve.types import ControlCommand, FloatArray


@dataclass(frozen=True)
class SafetyStop:
    """The drive firmware's watchdogs (``[faults.safety]``).

    Two faults trigger a controlled stop: a module whose measured steering angle stays
    more than ``steer_error_limit`` from the controller's set point for
    ``steer_error_time`` (a stuck or far too slow steering motor), and wheels that slip
    so much that the yaw rate their encoders imply (least-squares forward kinematics)
    differs from the gyro's by more than ``slip_yaw_limit`` for ``slip_time`` (the
    robot spins out).  The stop: every wheel's set point goes to 0 (the plant ramps it down at its
    ``max_wheel_accel``), steering holds where it is, and once the robot is at rest
    (or ``stop_timeout`` later) the plant reports ``terminated`` so the run ends there.
    The thresholds sit above what a healthy module shows: the module logic turns a
    module at most 90 degrees, at ``max_steer_rate`` (10 rad/s: 0.16 s) behind a 20 ms
    lag and one period of latency, which lags the set point by up to about 0.3 rad for
    less than 0.16 s; a longer-lasting error means the module does not follow.  On a
    healthy MuJoCo robot the encoder and gyro yaw rates differed by at most 0.06 rad/s
    sustained over 0.2 s on the built-in trajectories (0.2 rad/s peak: servo lags, tyre
    creep, gyro noise); one spinning out on a 0.05-friction patch showed 3.6 rad/s.
    """

    kind: ClassVar[str] = "safety"
    enabled: bool = True
    """True: watch and stop; False: let the controller fight on."""
    steer_error_limit: float = 0.25
    """Steering error that counts as a fault [rad]."""
    steer_error_time: float = 0.25
    """How long the error must last [s]."""
    slip_yaw_limit: float = 1.5
    """Encoder-vs-gyro yaw-rate mismatch that counts as a spin-out [rad/s]."""
    slip_time: float = 0.2
    """How long the mismatch must last [s]."""
    stop_timeout: float = 2.0
    """Longest time from the trigger to ``terminated`` [s]."""

    def validate(self, where: str) -> None:
        """Raise a ConfigError naming ``<where>.<field>`` for a value out of range."""
        if not isinstance(self.enabled, bool):
            raise ConfigError(f"{where}.enabled: expected true or false, got {self.enabled!r}")
        for name in ("steer_error_limit", "steer_error_time", "stop_timeout",
                     "slip_yaw_limit", "slip_time"):
            value = getattr(self, name)
            if not value >= 0.0:
                raise ConfigError(f"{where}.{name}: expected a number >= 0, got {value!r}")


class SafetyWatchdog:
    """The two watchdogs of :class:`SafetyStop` over one run.

    Call :meth:`reset` at the plant's reset and :meth:`update` after each step with the
    controller's command; once :attr:`stop_time` is set the plant must apply the
    controlled stop (wheels to 0, steering at :attr:`hold`).

    Parameters
    ----------
    settings : SafetyStop
        Thresholds (``enabled=False``: the watchdog never triggers).
    params : RobotParams
        The robot (forward kinematics of the encoders).
    dt : float
        Control period [s].
    """

    def __init__(self, settings: SafetyStop, params: RobotParams, dt: float) -> None:
        self.settings = settings
        self.params = params
        self.dt = dt
        n = params.n_modules
        self._err_steps = np.zeros(n, dtype=int)
        self._slip_steps = 0
        self.hold: FloatArray = np.zeros(n)
        """Steering angles held during the stop [rad] in {B}."""
        self.stop_time: float | None = None
        """Time a watchdog began a controlled stop [s], or None."""
        self.stop_reason: str | None = None
        """``"steering"`` or ``"slip"``: which watchdog stopped the robot, or None."""

    def reset(self) -> None:
        """Forget the counters and any stop."""
        self._err_steps[:] = 0
        self._slip_steps = 0
        self.stop_time = None
        self.stop_reason = None

    def update(self, command: ControlCommand, ps: PlantStep) -> bool:
        """Count this period's errors; True once a controlled stop has ended."""
        cfg = self.settings
        t = ps.observation.time
        if not cfg.enabled:
            return False
        if self.stop_time is None:
            enc = ps.observation.modules
            measured = enc.angles
            err = np.abs(wrap_angle(command.modules.angles - measured))
            self._err_steps = np.where(err > cfg.steer_error_limit, self._err_steps + 1, 0)
            w = np.empty(2 * enc.n)
            w[0::2] = enc.speeds * np.cos(measured)
            w[1::2] = enc.speeds * np.sin(measured)
            omega_enc = float(self.params.module_pinv[2] @ w)
            slipping = abs(omega_enc - ps.observation.yaw_rate) > cfg.slip_yaw_limit
            self._slip_steps = self._slip_steps + 1 if slipping else 0
            steer_fault = np.any(self._err_steps * self.dt >= cfg.steer_error_time - 1e-9)
            if steer_fault or self._slip_steps * self.dt >= cfg.slip_time - 1e-9:
                self.stop_time = t
                self.stop_reason = "steering" if steer_fault else "slip"
                self.hold = measured.copy()
            return False
        v = ps.true_twist
        at_rest = math.hypot(v.vx, v.vy) < 0.01 and abs(v.omega) < 0.02
        return at_rest or t - self.stop_time >= cfg.stop_timeout
