"""Plant and sensor settings (the ``[plant]`` and ``[plant.sensors]`` tables of a run TOML).

Every field has a documented default; :meth:`PlantConfig.from_dict` validates a TOML
table once and names the offending field (``plant.<field>``) in its error.  Actuator
fields left at ``None`` take the robot's own values (``RobotParams.limits`` and
``RobotParams.physical``), so one robot file describes one robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.validation import known_keys, number


def _number(value: Any, where: str, *, minimum: float = 0.0, strict: bool = False,
            allow_inf: bool = False, maximum: float | None = None) -> float:
    """A validated float: finite (or +inf when allowed), >= minimum (> when strict)."""
    return number(value, where, minimum=minimum, strict=strict, allow_inf=allow_inf,
                  maximum=maximum)


def _triple(value: Any, where: str, *, nonneg: bool) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(f"{where}: expected [x, y, theta] (3 numbers), got {value!r}")
    lo = 0.0 if nonneg else -math.inf
    return tuple(_number(v, f"{where}[{i}]", minimum=lo) for i, v in enumerate(value))  # type: ignore[return-value]


def _per_module(value: Any, where: str, *, minimum: float) -> tuple[float, ...]:
    """One number for every module, or a list with one number per module."""
    if isinstance(value, (list, tuple)):
        if len(value) == 0:
            raise ConfigError(f"{where}: expected a number or a non-empty list, got []")
        return tuple(_number(v, f"{where}[{i}]", minimum=minimum) for i, v in enumerate(value))
    return (_number(value, where, minimum=minimum),)


def _check_table(d: Any, cls: type, where: str) -> dict[str, Any]:
    return known_keys(d, (f.name for f in fields(cls)), where)


@dataclass(frozen=True)
class SensorConfig:
    """The sensors a controller sees: pose (odometry / localisation), gyro, module encoders.

    Defaults model the paper robot's sensing (an OPS-9-style odometry module fusing
    dead wheels and a gyro at 100 Hz, a BMI088 IMU, motor encoders): sub-millimetre
    white noise on the pose, a few mrad/s on the gyro.  :meth:`ideal` gives noise-free
    sensors.
    """

    pose_rate_hz: float = 100.0
    """Pose update rate [Hz]; at most one update per control period is delivered, and
    periods without a new update report ``pose=None`` (the runner dead-reckons)."""
    pose_noise_std: tuple[float, float, float] = (0.0005, 0.0005, 0.001)
    """Standard deviation of white Gaussian noise on the measured pose [m, m, rad] in {W}."""
    pose_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Constant offset added to every measured pose [m, m, rad] in {W}."""
    pose_dropout_prob: float = 0.0
    """Probability that a pose update is lost (independent per update) [-], in [0, 1)."""
    yaw_rate_noise_std: float = 0.003
    """Gyro white-noise standard deviation [rad/s] (BMI088: ~0.014 deg/s/sqrt(Hz))."""
    yaw_rate_bias: float = 0.0
    """Constant gyro bias [rad/s]."""
    encoder_speed_noise_std: float = 0.002
    """White noise on each wheel's measured ground speed [m/s]."""
    encoder_angle_noise_std: float = 0.001
    """White noise on each module's measured steering angle [rad]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            where = f"sensors.{f.name}"
            if f.name in ("pose_noise_std", "pose_bias"):
                object.__setattr__(self, f.name, _triple(v, where, nonneg=f.name.endswith("std")))
            elif f.name == "pose_rate_hz":
                object.__setattr__(self, f.name, _number(v, where, strict=True))
            elif f.name == "pose_dropout_prob":
                object.__setattr__(self, f.name, _number(v, where, maximum=1.0))
            elif f.name == "yaw_rate_bias":
                object.__setattr__(self, f.name, _number(v, where, minimum=-math.inf))
            else:
                object.__setattr__(self, f.name, _number(v, where))

    @classmethod
    def ideal(cls) -> SensorConfig:
        """Noise-free, bias-free sensors delivering every pose update."""
        return cls(pose_noise_std=(0.0, 0.0, 0.0), yaw_rate_noise_std=0.0,
                   encoder_speed_noise_std=0.0, encoder_angle_noise_std=0.0)

    @classmethod
    def from_dict(cls, d: object, where: str = "plant.sensors") -> SensorConfig:
        """Validate a ``[plant.sensors]`` table; errors name ``<where>.<field>``."""
        d = _check_table(d, cls, where)
        try:
            return cls(**d)
        except ConfigError as e:
            raise ConfigError(f"{where}.{str(e).removeprefix('sensors.')}") from None


@dataclass(frozen=True)
class Actuators:
    """The servo lags and limits a plant applies, after the config's overrides."""

    steer_time_constant: float
    """Steering servo lag [s]."""
    drive_time_constant: float
    """Drive speed-loop lag [s]."""
    max_steer_rate: float
    """Steering-rate limit [rad/s]."""
    max_wheel_accel: float
    """Wheel ground-acceleration limit [m/s^2]."""
    max_wheel_speed: float
    """Wheel ground-speed saturation [m/s]."""


@dataclass(frozen=True)
class PlantConfig:
    """How the simulated robot deviates from the controller's ideal model.

    The ``kinematic`` plant uses only ``sensors``; the ``actuated`` plant uses all
    fields.  ``None`` actuator fields take the robot's values.
    """

    substep: float = 0.001
    """Internal integration step of the actuated plant [s]; the control period must be a
    whole multiple of it (1 ms resolves the 10–20 ms servo lags to < 5 %)."""
    latency_steps: int = 1
    """Command latency [control periods]: a command computed at step k takes effect at
    step k + latency_steps (one period: compute, then bus transfer, on a 100 Hz loop)."""
    steer_time_constant: float | None = None
    """First-order lag of the steering servo [s] (>= 0; 0 = none);
    None = ``robot.physical.steer_time_constant``."""
    drive_time_constant: float | None = None
    """First-order lag of the drive speed loop [s] (>= 0; 0 = none);
    None = ``robot.physical.drive_time_constant``."""
    max_steer_rate: float | None = None
    """Steering-rate limit of the servo [rad/s] (> 0, ``inf`` = none);
    None = ``robot.limits.max_steer_rate``."""
    max_wheel_accel: float | None = None
    """Wheel ground-acceleration limit [m/s^2] (> 0, ``inf`` = none);
    None = ``robot.limits.max_wheel_accel``."""
    max_wheel_speed: float | None = None
    """Wheel ground-speed saturation of the drive [m/s] (> 0, ``inf`` = none): faster
    setpoints are clipped, as a motor at its top speed does;
    None = ``robot.limits.max_wheel_speed``."""
    slip_scale: tuple[float, ...] = (1.0,)
    """Ground speed / wheel speed of each module [-] (one value = every module);
    below 1 the wheel slips, the encoder over-reports."""
    slip_bias: tuple[float, ...] = (0.0,)
    """Ground-speed offset of each module along its rolling direction [m/s]
    (one value = every module)."""
    sensors: SensorConfig | None = None
    """Sensor model; None = the plant's default: ideal sensors for ``kinematic``,
    ``SensorConfig()`` (noisy, like the real robot) for ``actuated`` and ``mujoco``."""

    def actuators(self, params: RobotParams) -> Actuators:
        """The lags and limits to simulate: each override, or the robot's own value."""

        def pick(override: float | None, robot_value: float) -> float:
            return robot_value if override is None else override

        ph, lim = params.physical, params.limits
        return Actuators(
            steer_time_constant=pick(self.steer_time_constant, ph.steer_time_constant),
            drive_time_constant=pick(self.drive_time_constant, ph.drive_time_constant),
            max_steer_rate=pick(self.max_steer_rate, lim.max_steer_rate),
            max_wheel_accel=pick(self.max_wheel_accel, lim.max_wheel_accel),
            max_wheel_speed=pick(self.max_wheel_speed, lim.max_wheel_speed),
        )

    def __post_init__(self) -> None:
        object.__setattr__(self, "substep", _number(self.substep, "plant.substep", strict=True))
        lat = self.latency_steps
        if not isinstance(lat, int) or isinstance(lat, bool) or lat < 0:
            raise ConfigError(f"plant.latency_steps: expected an integer >= 0, got {lat!r}")
        for name in ("steer_time_constant", "drive_time_constant"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _number(v, f"plant.{name}"))
        for name in ("max_steer_rate", "max_wheel_accel", "max_wheel_speed"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _number(v, f"plant.{name}", strict=True,
                                                       allow_inf=True))
        object.__setattr__(self, "slip_scale",
                           _per_module(self.slip_scale, "plant.slip_scale", minimum=0.0))
        object.__setattr__(self, "slip_bias",
                           _per_module(self.slip_bias, "plant.slip_bias", minimum=-math.inf))
        if self.sensors is not None and not isinstance(self.sensors, SensorConfig):
            raise ConfigError(f"plant.sensors: expected a SensorConfig, got {self.sensors!r}")

    def sensors_for(self, plant: str) -> SensorConfig:
        """The sensor model the named plant uses (see ``sensors``)."""
        if self.sensors is not None:
            return self.sensors
        return SensorConfig.ideal() if plant == "kinematic" else SensorConfig()

    @classmethod
    def from_dict(cls, d: object, where: str = "plant") -> PlantConfig:
        """Validate a ``[plant]`` table (with an optional ``sensors`` sub-table).

        Raises
        ------
        ConfigError
            Naming ``<where>.<field>``, the value and what was expected.
        """
        d = dict(_check_table(d, cls, where))
        if "sensors" in d:
            d["sensors"] = SensorConfig.from_dict(d["sensors"], where=f"{where}.sensors")
        try:
            return cls(**d)
        except ConfigError as e:
            raise ConfigError(f"{where}.{str(e).removeprefix('plant.')}") from None

