"""The fault types: what a fault is (:class:`Fault`, :class:`PlantFault`, the extension
points) and the six built-in kinds, frozen dataclasses with units.

The built-in kinds are data: :class:`~triswerve.sim.faults.plant.FaultyPlant` knows how
to apply each one.  A fault of your own brings its behaviour with it: implement
:class:`PlantFault` and put an instance in a
:class:`~triswerve.sim.faults.config.FaultConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.sim.base import PlantStep
from triswerve.types import ControlCommand


@runtime_checkable
class Fault(Protocol):
    """Anything a :class:`~triswerve.sim.faults.config.FaultConfig` holds."""

    kind: ClassVar[str]
    """Name of the kind: the ``[faults.NAME]`` table and ``--fault NAME``."""

    def validate(self, where: str) -> None:
        """Raise a ConfigError naming ``<where>.<field>`` for a value out of range."""
        ...


@runtime_checkable
class PlantFault(Fault, Protocol):
    """A fault that applies itself: the extension point for faults of your own.

    Each period the wrapper plant calls :meth:`command` on the command it is about to
    apply (after the built-in faults) and :meth:`observe` on what the plant returns
    (after the built-in sensor faults); :meth:`reset` at every plant reset.  One seed
    must give one run: draw randomness only from a generator seeded in :meth:`reset`.
    """

    def reset(self, *, seed: int | None, params: RobotParams) -> None:
        """Start a run (``seed``: the plant's seed, or None for fresh entropy)."""
        ...

    def command(self, t: float, command: ControlCommand, last: PlantStep) -> ControlCommand:
        """The command the plant gets in the period starting at ``t`` [s]; ``last`` is
        the plant's previous step (ground truth included)."""
        ...

    def observe(self, t: float, step: PlantStep) -> PlantStep:
        """The step as the controller gets it (``t``: the step's time [s])."""
        ...

    def active(self, t: float) -> bool:
        """Whether the fault acts at time ``t`` [s] (counted in ``faults_active``)."""
        ...


def _at_least(v: float, lo: float, where: str) -> None:
    if not v >= lo:
        raise ConfigError(f"{where}: expected a number >= {lo:g}, got {v!r}")


@dataclass(frozen=True)
class LowFriction:
    """A low-friction floor patch: the rectangle [x_min, x_max] x [y_min, y_max] in {W}."""

    kind: ClassVar[str] = "low_friction"
    x_min: float = 1.0
    """Patch start along world x [m]."""
    x_max: float = 2.0
    """Patch end along world x [m]."""
    y_min: float = -100.0
    """Patch start along world y [m] (default: a band across the whole floor)."""
    y_max: float = 100.0
    """Patch end along world y [m]."""
    friction: float = 0.2
    """Wheel-floor friction coefficient on the patch (``mujoco``) [-] (nominal 0.8)."""
    actuated_slip_scale: float = 0.7
    """Ground speed / wheel speed on the patch (``actuated``) [-]."""

    def validate(self, where: str) -> None:
        if not self.x_max > self.x_min:
            raise ConfigError(f"{where}.x_max: expected > x_min ({self.x_min}), got {self.x_max}")
        if not self.y_max > self.y_min:
            raise ConfigError(f"{where}.y_max: expected > y_min ({self.y_min}), got {self.y_max}")
        _at_least(self.friction, 0.0, f"{where}.friction")
        _at_least(self.actuated_slip_scale, 0.0, f"{where}.actuated_slip_scale")


@dataclass(frozen=True)
class SlowSteering:
    """Steering motors slower than the robot's ``max_steer_rate``."""

    kind: ClassVar[str] = "slow_steering"
    rate_scale: float = 0.25
    """Steering-rate limit as a fraction of ``limits.max_steer_rate`` [-], in (0, 1]."""
    module: int = -1
    """Affected module (0-based), or -1 for all."""
    start: float = 0.0
    """Time the fault begins [s]."""

    def validate(self, where: str) -> None:
        if not (0.0 < self.rate_scale <= 1.0):
            raise ConfigError(f"{where}.rate_scale: expected a number in (0, 1], "
                              f"got {self.rate_scale}")
        _at_least(self.start, 0.0, f"{where}.start")


@dataclass(frozen=True)
class StuckModule:
    """One module's steering frozen (its wheel still drives)."""

    kind: ClassVar[str] = "stuck_module"
    module: int = 0
    """The stuck module (0-based)."""
    angle: float | None = None
    """Steering angle it is stuck at [rad] in {B}; None: the angle it has at ``start``."""
    start: float = 0.0
    """Time the fault begins [s]."""

    def validate(self, where: str) -> None:
        _at_least(self.start, 0.0, f"{where}.start")


@dataclass(frozen=True)
class PoseDropout:
    """Lost pose updates in a time window."""

    kind: ClassVar[str] = "pose_dropout"
    start: float = 1.0
    """Window start [s]."""
    duration: float = 0.5
    """Window length [s]."""
    probability: float = 1.0
    """Probability that each pose update in the window is lost [-], in (0, 1]."""

    def validate(self, where: str) -> None:
        _at_least(self.start, 0.0, f"{where}.start")
        _at_least(self.duration, 0.0, f"{where}.duration")
        if not (0.0 < self.probability <= 1.0):
            raise ConfigError(f"{where}.probability: expected a number in (0, 1], "
                              f"got {self.probability}")


@dataclass(frozen=True)
class NoiseBurst:
    """Extra white noise on the measured pose and yaw rate in a time window."""

    kind: ClassVar[str] = "noise_burst"
    start: float = 1.0
    """Window start [s]."""
    duration: float = 1.0
    """Window length [s]."""
    std_xy: float = 0.01
    """Standard deviation of the extra noise on x and y [m] in {W}."""
    std_theta: float = 0.02
    """Standard deviation of the extra noise on theta [rad]."""
    std_yaw_rate: float = 0.0
    """Standard deviation of the extra gyro noise [rad/s]."""

    def validate(self, where: str) -> None:
        for name in ("start", "duration", "std_xy", "std_theta", "std_yaw_rate"):
            _at_least(getattr(self, name), 0.0, f"{where}.{name}")


@dataclass(frozen=True)
class Payload:
    """Extra mass carried on the chassis."""

    kind: ClassVar[str] = "payload"
    mass: float = 2.0
    """Payload mass [kg]."""
    x: float = 0.0
    """Payload centre of mass, forward of the robot centre [m] in {B}."""
    y: float = 0.0
    """Payload centre of mass, left of the robot centre [m] in {B}."""
    z: float = 0.0
    """Height of the payload above the chassis top [m]."""

    def validate(self, where: str) -> None:
        _at_least(self.mass, 0.0, f"{where}.mass")
        _at_least(self.z, 0.0, f"{where}.z")


BUILTIN_FAULTS: tuple[type[Fault], ...] = (LowFriction, SlowSteering, StuckModule,
                                           PoseDropout, NoiseBurst, Payload)
"""The built-in fault kinds (the safety watchdog's settings are not a fault)."""
