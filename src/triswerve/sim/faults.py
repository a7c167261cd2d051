"""Faults injected into the ``actuated`` and ``mujoco`` plants, to test a controller's
behaviour when the robot misbehaves.

Six kinds, each a frozen dataclass (fields with units below), from a run config's
``[faults]`` table or the track CLI's ``--fault NAME[:FIELD=VALUE,...]``:

===================  ======================================================================
``low_friction``     a rectangle of floor where wheels lose grip.  ``mujoco``: the wheels
                     whose centres are on it get friction ``friction``; ``actuated`` (no
                     forces): their ground speed is ``actuated_slip_scale`` x wheel speed.
``slow_steering``    steering motors that turn only ``rate_scale`` x ``max_steer_rate``
                     from ``start`` on (all modules, or one).
``stuck_module``     one module's steering freezes from ``start`` at ``angle`` (default: the
                     angle it has then); its wheel keeps driving as commanded.
``pose_dropout``     pose updates lost with ``probability`` in ``[start, start + duration)``
                     (the runner dead-reckons from encoders and gyro).
``noise_burst``      extra white noise on the measured pose (and gyro) in a time window.
``payload``          extra mass on the chassis.  ``mujoco``: a rigid body of ``mass`` at
                     (``x``, ``y``, ``z``) in {B}; ``actuated`` (no masses): the wheels'
                     acceleration limit scales by M / (M + mass) and the drive lag by
                     (M + mass) / M, M the robot's mass (the same motor torque moves more).
===================  ======================================================================

:func:`make_faulty_plant` builds the plant with the construction-time faults (payload)
and wraps it in :class:`FaultyPlant`, which applies the others each period.  The wrapper
keeps the Plant contract (``reset`` / ``step``, one seed gives one run) and reports in
``PlantStep.info``: ``faults_active`` (how many are acting this period),
``wheels_on_patch`` and ``pose_dropped``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import transform_points
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Observation, Plant, PlantStep
from triswerve.sim.config import PlantConfig
from triswerve.types import ControlCommand, ModuleStates, Pose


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
    enabled: int = 1
    """1: watch and stop; 0: let the controller fight on."""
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
        if self.enabled not in (0, 1):
            raise ConfigError(f"{where}.enabled: expected 0 or 1, got {self.enabled}")
        _at_least(self.steer_error_limit, 0.0, f"{where}.steer_error_limit")
        _at_least(self.steer_error_time, 0.0, f"{where}.steer_error_time")
        _at_least(self.stop_timeout, 0.0, f"{where}.stop_timeout")
        _at_least(self.slip_yaw_limit, 0.0, f"{where}.slip_yaw_limit")
        _at_least(self.slip_time, 0.0, f"{where}.slip_time")


Fault = (LowFriction | SlowSteering | StuckModule | PoseDropout | NoiseBurst | Payload
         | SafetyStop)
FAULT_TYPES: dict[str, type] = {c.kind: c for c in (LowFriction, SlowSteering, StuckModule,
                                                     PoseDropout, NoiseBurst, Payload,
                                                     SafetyStop)}
"""Fault name -> class."""
FAULTY_PLANTS = ("actuated", "mujoco")
"""Plants faults can be injected into (the kinematic plant has no modules to break)."""


def _at_least(v: float, lo: float, where: str) -> None:
    if not v >= lo:
        raise ConfigError(f"{where}: expected a number >= {lo:g}, got {v!r}")


def _coerce(value: Any, annotation: str, where: str) -> Any:
    """A TOML / CLI value as the field's type (``float``, ``int`` or ``float | None``)."""
    if isinstance(value, str):
        text = value.strip()
        if annotation == "float | None" and text.lower() in ("none", "hold", ""):
            return None
        try:
            value = int(text) if annotation == "int" else float(text)
        except ValueError:
            kind = "an integer" if annotation == "int" else "a number"
            raise ConfigError(f"{where}: expected {kind}, got {text!r}") from None
    if value is None and annotation == "float | None":
        return None
    if annotation == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def make_fault(name: str, values: dict[str, Any], where: str | None = None) -> Fault:
    """Build and validate one fault from its name and field values.

    Raises
    ------
    ConfigError
        Unknown fault or field, or a value of the wrong type or range, naming
        ``<where>.<field>``.
    """
    where = where or f"faults.{name}"
    cls = FAULT_TYPES.get(name)
    if cls is None:
        raise ConfigError(f"{where}: unknown fault '{name}'; expected one of "
                          f"{', '.join(FAULT_TYPES)}")
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: expected a table of fields, got {values!r}")
    known = {f.name: str(f.type) for f in fields(cls)}
    kw = {}
    for key, v in values.items():
        if key not in known:
            raise ConfigError(f"{where}.{key}: unknown field; expected one of {sorted(known)}")
        kw[key] = _coerce(v, known[key], f"{where}.{key}")
    fault: Fault = cls(**kw)
    fault.validate(where)
    return fault


@dataclass(frozen=True)
class FaultConfig:
    """The faults of one run (the ``[faults]`` table)."""

    faults: tuple[Fault, ...] = ()
    """Faults in the order given; several of one kind are allowed except ``payload``."""

    def __post_init__(self) -> None:
        if sum(isinstance(f, Payload) for f in self.faults) > 1:
            raise ConfigError("faults.payload: at most one payload; add the masses up")
        if sum(isinstance(f, SafetyStop) for f in self.faults) > 1:
            raise ConfigError("faults.safety: given more than once")

    @property
    def safety(self) -> SafetyStop:
        """The steering watchdog's settings (default :class:`SafetyStop`)."""
        found = self.of(SafetyStop)
        return found[-1] if found else SafetyStop()

    def __bool__(self) -> bool:
        return bool(self.faults)

    def of(self, cls: type) -> list[Any]:
        """The faults of one kind."""
        return [f for f in self.faults if isinstance(f, cls)]

    @classmethod
    def from_dict(cls, d: Any, where: str = "faults") -> FaultConfig:
        """Validate a ``[faults]`` table: ``[faults.NAME]`` sub-tables, or arrays of tables
        ``[[faults.NAME]]`` for several faults of one kind."""
        if not isinstance(d, dict):
            raise ConfigError(f"{where}: expected a table, got {d!r}")
        out: list[Fault] = []
        for name, value in d.items():
            items = value if isinstance(value, list) else [value]
            for i, item in enumerate(items):
                w = f"{where}.{name}" + (f"[{i}]" if isinstance(value, list) else "")
                out.append(make_fault(name, item, w))
        return cls(tuple(out))

    @classmethod
    def from_cli(cls, specs: list[str] | None) -> FaultConfig:
        """Parse ``--fault NAME[:FIELD=VALUE,...]`` arguments."""
        out: list[Fault] = []
        for spec in specs or []:
            name, _, rest = spec.partition(":")
            values: dict[str, str] = {}
            for part in filter(None, (p.strip() for p in rest.split(","))):
                key, eq, val = part.partition("=")
                if not eq:
                    raise ConfigError(f"--fault {spec}: expected FIELD=VALUE, got '{part}'")
                values[key.strip()] = val
            out.append(make_fault(name.strip(), values, f"--fault {name.strip()}"))
        return cls(tuple(out))

    def merged(self, other: FaultConfig) -> FaultConfig:
        """These faults followed by ``other``'s."""
        return FaultConfig(self.faults + other.faults)


def robot_mass(params: RobotParams) -> float:
    """Total mass of the robot: chassis plus modules [kg]."""
    return params.physical.body_mass + params.n_modules * params.physical.module_mass


class FaultyPlant:
    """A plant with faults applied each period (see the module docstring).

    Parameters
    ----------
    plant : Plant
        An ``actuated`` or ``mujoco`` plant (already built with any payload).
    faults : FaultConfig
        What to inject.
    params : RobotParams
        The robot (module positions for the friction patch, steering-rate limit).
    """

    def __init__(self, plant: Plant, faults: FaultConfig, params: RobotParams) -> None:
        self.plant = plant
        self.faults = faults
        self.params = params
        self.dt = plant.dt
        self.name = getattr(plant, "name", "plant")
        n = params.n_modules
        for f in faults.of(SlowSteering) + faults.of(StuckModule):
            if not (-1 if isinstance(f, SlowSteering) else 0) <= f.module < n:
                raise ConfigError(f"faults.{f.kind}.module: expected a module index in "
                                  f"[0, {n - 1}], got {f.module}")
        if faults.of(LowFriction) and not (hasattr(plant, "set_wheel_friction")
                                           or hasattr(plant, "slip_scale")):
            raise ConfigError(f"faults.low_friction: plant '{self.name}' has no wheels to "
                              f"slip; use one of {', '.join(FAULTY_PLANTS)}")
        self._base_slip = np.array(getattr(plant, "slip_scale", np.ones(n)), dtype=float)
        self._base_mu = (np.array(plant.wheel_friction) if hasattr(plant, "wheel_friction")
                         else np.full(n, params.physical.friction))
        self._rng = np.random.default_rng(0)
        self._steps = 0
        self._last: PlantStep | None = None
        self._angles = np.zeros(n)
        self._stuck: dict[int, float] = {}
        self._on_patch = 0
        self._err_steps = np.zeros(n, dtype=int)
        self._hold = np.zeros(n)
        self._slip_steps = 0
        self.stop_time: float | None = None
        """Time a watchdog began a controlled stop [s], or None."""
        self.stop_reason: str | None = None
        """``"steering"`` or ``"slip"``: which watchdog stopped the robot, or None."""

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Reset the plant and the faults; the faults' randomness is seeded from ``seed``."""
        entropy = None if seed is None else [int(seed), 0xFA]
        self._rng = np.random.default_rng(np.random.SeedSequence(entropy))
        self._steps = 0
        self._stuck = {}
        self._err_steps[:] = 0
        self._slip_steps = 0
        self.stop_time = None
        self.stop_reason = None
        ps = self.plant.reset(seed=seed, initial_state=initial_state)
        self._angles = ps.true_modules.angles.copy()
        self._apply_floor(ps.true_pose)
        self._last = ps
        return self._observe(ps)

    def step(self, command: ControlCommand) -> PlantStep:
        """Apply the command-side faults, step the plant, then the sensor-side ones."""
        t = self._steps * self.dt
        if self._last is None:
            raise RuntimeError("FaultyPlant.step() before reset()")
        speeds = command.modules.speeds.copy()
        angles = command.modules.angles.copy()
        if self.stop_time is not None:
            # Controlled stop: wheels to 0 (the plant's acceleration limit ramps them),
            # steering held.
            speeds[:] = 0.0
            angles = self._hold.copy()
        lim = self.params.limits.max_steer_rate * self.dt
        for f in self.faults.of(SlowSteering):
            if t >= f.start:
                sel = slice(None) if f.module < 0 else slice(f.module, f.module + 1)
                # Rate limit against the previous (faulty) set point: a slower motor.
                step = f.rate_scale * lim
                angles[sel] = self._angles[sel] + np.clip(angles[sel] - self._angles[sel],
                                                          -step, step)
        for f in self.faults.of(StuckModule):
            if t >= f.start:
                if f.module not in self._stuck:
                    actual = float(self._last.true_modules.angles[f.module])
                    self._stuck[f.module] = actual if f.angle is None else float(f.angle)
                angles[f.module] = self._stuck[f.module]
        self._angles = angles
        cmd = ControlCommand(command.twist, ModuleStates(speeds, angles))
        ps = self.plant.step(cmd)
        self._steps += 1
        self._apply_floor(ps.true_pose)
        self._last = ps
        terminated = self._watchdog(command, ps)
        out = self._observe(ps)
        return replace(out, terminated=True) if terminated and not out.terminated else out

    def _watchdog(self, command: ControlCommand, ps: PlantStep) -> bool:
        """Update the steering watchdog; True once a controlled stop has ended."""
        cfg = self.faults.safety
        t = ps.observation.time
        if not cfg.enabled:
            return False
        if self.stop_time is None:
            enc = ps.observation.modules
            measured = enc.angles
            err = np.abs((command.modules.angles - measured + np.pi) % (2 * np.pi) - np.pi)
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
                self._hold = measured.copy()
            return False
        v = ps.true_twist
        at_rest = math.hypot(v.vx, v.vy) < 0.01 and abs(v.omega) < 0.02
        return at_rest or t - self.stop_time >= cfg.stop_timeout

    # -- internals -----------------------------------------------------------------
    def _active(self, t: float) -> int:
        n = 0
        for f in self.faults.faults:
            if isinstance(f, (SlowSteering, StuckModule)):
                n += t >= f.start
            elif isinstance(f, (PoseDropout, NoiseBurst)):
                n += f.start <= t < f.start + f.duration
        return n

    def _apply_floor(self, pose: Pose) -> None:
        """Set each wheel's grip for the coming period from where it is now."""
        patches = self.faults.of(LowFriction)
        if not patches:
            return
        wheels = transform_points(self.params.module_positions, pose.as_array())
        mu = self._base_mu.copy()
        slip = self._base_slip.copy()
        for f in patches:
            on = ((wheels[:, 0] >= f.x_min) & (wheels[:, 0] <= f.x_max)
                  & (wheels[:, 1] >= f.y_min) & (wheels[:, 1] <= f.y_max))
            mu = np.where(on, np.minimum(mu, f.friction), mu)
            slip = np.where(on, slip * f.actuated_slip_scale, slip)
        self._on_patch = int(np.count_nonzero(mu < self._base_mu) +
                             np.count_nonzero((mu >= self._base_mu) & (slip < self._base_slip)))
        setter = getattr(self.plant, "set_wheel_friction", None)
        if setter is not None:
            setter(mu)
        else:
            self.plant.slip_scale = slip  # type: ignore[attr-defined]

    def _observe(self, ps: PlantStep) -> PlantStep:
        t = ps.observation.time
        obs = ps.observation
        pose = obs.pose
        yaw_rate = obs.yaw_rate
        dropped = 0.0
        # Draw every period (fixed order) so that one fault's noise does not shift another's.
        u_drop = self._rng.random(max(1, len(self.faults.of(PoseDropout))))
        for i, f in enumerate(self.faults.of(PoseDropout)):
            if f.start <= t < f.start + f.duration and u_drop[i] < f.probability:
                pose = None
                dropped = 1.0
        for f in self.faults.of(NoiseBurst):
            z = self._rng.standard_normal(4)
            if f.start <= t < f.start + f.duration:
                if pose is not None:
                    pose = Pose(pose.x + f.std_xy * z[0], pose.y + f.std_xy * z[1],
                                pose.theta + f.std_theta * z[2])
                yaw_rate = yaw_rate + f.std_yaw_rate * z[3]
        info = dict(ps.info)
        info["faults_active"] = float(self._active(t))
        info["pose_dropped"] = dropped
        info["safety_stop"] = 0.0 if self.stop_time is None else 1.0
        if self.faults.of(LowFriction):
            info["wheels_on_patch"] = float(self._on_patch)
        new_obs = Observation(time=obs.time, pose=pose, yaw_rate=float(yaw_rate),
                              modules=obs.modules)
        return replace(ps, observation=new_obs, info=info)


def make_faulty_plant(name: str, params: RobotParams, config: PlantConfig | None,
                      faults: FaultConfig, *, dt: float = 0.01) -> Plant:
    """The named plant with ``faults``; without faults, exactly ``make_plant``'s plant.

    Raises
    ------
    ConfigError
        Faults on a plant other than ``actuated`` / ``mujoco``, or a bad fault field.
    """
    from triswerve.sim.factory import make_plant

    if not faults:
        return make_plant(name, params, config, dt=dt)
    if name not in FAULTY_PLANTS:
        raise ConfigError(f"faults: plant '{name}' cannot take faults; use one of "
                          f"{', '.join(FAULTY_PLANTS)}")
    cfg = config or PlantConfig()
    payload = faults.of(Payload)
    plant: Plant
    if name == "mujoco":
        from triswerve.sim.mujoco_model import ModelOptions
        from triswerve.sim.mujoco_plant import MujocoPlant

        opt = ModelOptions()
        if payload:
            p = payload[0]
            opt = replace(opt, payload_mass=p.mass, payload_offset=(p.x, p.y, p.z))
        plant = MujocoPlant(params, cfg, dt=dt, options=opt)
    else:
        if payload:
            m = robot_mass(params)
            ratio = (m + payload[0].mass) / m
            act = cfg.actuators(params)
            cfg = replace(cfg, max_wheel_accel=act.max_wheel_accel / ratio,
                          drive_time_constant=act.drive_time_constant * ratio)
        plant = make_plant(name, params, cfg, dt=dt)
    return FaultyPlant(plant, faults, params)
