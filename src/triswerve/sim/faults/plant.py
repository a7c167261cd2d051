"""The fault-injecting plant: :class:`FaultyPlant` wraps an ``actuated`` or ``mujoco``
plant and applies a :class:`~triswerve.sim.faults.config.FaultConfig` each period;
:func:`make_faulty_plant` builds one from a plant name.

The wrapper keeps the Plant contract (``reset`` / ``step``, one seed gives one run) and
reports in ``PlantStep.info``: ``faults_active`` (how many are acting this period),
``wheels_on_patch``, ``pose_dropped`` and ``safety_stop``.  Order each period: the
safety watchdog's stop, the built-in command faults, your
:class:`~triswerve.sim.faults.types.PlantFault` s' ``command``; the plant step; the
built-in sensor faults, your faults' ``observe``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import transform_points
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Observation, Plant, PlantStep
from triswerve.sim.config import PlantConfig
from triswerve.sim.faults.config import FaultConfig
from triswerve.sim.faults.types import (
    LowFriction,
    NoiseBurst,
    Payload,
    PlantFault,
    PoseDropout,
    SlowSteering,
    StuckModule,
)
from triswerve.sim.safety import SafetyWatchdog
from triswerve.types import DEFAULT_DT, ControlCommand, ModuleStates, Pose

FAULTY_PLANTS = ("actuated", "mujoco")
"""Plants faults can be injected into (the kinematic plant has no modules to break)."""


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
        steered: list[SlowSteering | StuckModule] = [*faults.of(SlowSteering),
                                                     *faults.of(StuckModule)]
        for f in steered:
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
        self.watchdog = SafetyWatchdog(faults.safety, params, self.dt)
        """The safety watchdogs (``faults.safety``)."""
        self._custom = [f for f in faults.faults if isinstance(f, PlantFault)]
        """Your faults, applied after the built-in ones."""

    @property
    def stop_time(self) -> float | None:
        """Time a watchdog began a controlled stop [s], or None."""
        return self.watchdog.stop_time

    @property
    def stop_reason(self) -> str | None:
        """``"steering"`` or ``"slip"``: which watchdog stopped the robot, or None."""
        return self.watchdog.stop_reason

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Reset the plant and the faults; the faults' randomness is seeded from ``seed``."""
        entropy = None if seed is None else [int(seed), 0xFA]
        self._rng = np.random.default_rng(np.random.SeedSequence(entropy))
        self._steps = 0
        self._stuck = {}
        self.watchdog.reset()
        for f in self._custom:
            f.reset(seed=seed, params=self.params)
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
            angles = self.watchdog.hold.copy()
        lim = self.params.limits.max_steer_rate * self.dt
        for f in self.faults.of(SlowSteering):
            if t >= f.start:
                sel = slice(None) if f.module < 0 else slice(f.module, f.module + 1)
                # Rate limit against the previous (faulty) set point: a slower motor.
                step = f.rate_scale * lim
                angles[sel] = self._angles[sel] + np.clip(angles[sel] - self._angles[sel],
                                                          -step, step)
        for stuck in self.faults.of(StuckModule):
            if t >= stuck.start:
                if stuck.module not in self._stuck:
                    actual = float(self._last.true_modules.angles[stuck.module])
                    self._stuck[stuck.module] = (actual if stuck.angle is None
                                                 else float(stuck.angle))
                angles[stuck.module] = self._stuck[stuck.module]
        cmd = ControlCommand(command.twist, ModuleStates(speeds, angles))
        for custom in self._custom:
            cmd = custom.command(t, cmd, self._last)
        self._angles = cmd.modules.angles
        ps = self.plant.step(cmd)
        self._steps += 1
        self._apply_floor(ps.true_pose)
        self._last = ps
        terminated = self.watchdog.update(command, ps)
        out = self._observe(ps)
        return replace(out, terminated=True) if terminated and not out.terminated else out

    # -- internals -----------------------------------------------------------------
    def _active(self, t: float) -> int:
        n = 0
        for f in self.faults.faults:
            if isinstance(f, (SlowSteering, StuckModule)):
                n += t >= f.start
            elif isinstance(f, (PoseDropout, NoiseBurst)):
                n += f.start <= t < f.start + f.duration
        return n + sum(f.active(t) for f in self._custom)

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
        for burst in self.faults.of(NoiseBurst):
            z = self._rng.standard_normal(4)
            if burst.start <= t < burst.start + burst.duration:
                if pose is not None:
                    pose = Pose(pose.x + burst.std_xy * z[0], pose.y + burst.std_xy * z[1],
                                pose.theta + burst.std_theta * z[2])
                yaw_rate = yaw_rate + burst.std_yaw_rate * z[3]
        info = dict(ps.info)
        info["faults_active"] = float(self._active(t))
        info["pose_dropped"] = dropped
        info["safety_stop"] = 0.0 if self.stop_time is None else 1.0
        if self.faults.of(LowFriction):
            info["wheels_on_patch"] = float(self._on_patch)
        new_obs = Observation(time=obs.time, pose=pose, yaw_rate=float(yaw_rate),
                              modules=obs.modules)
        out = replace(ps, observation=new_obs, info=info)
        for custom in self._custom:
            out = custom.observe(t, out)
        return out


def make_faulty_plant(name: str, params: RobotParams, config: PlantConfig | None,
                      faults: FaultConfig, *, dt: float = DEFAULT_DT) -> Plant:
    """The named plant with ``faults``; without faults, exactly ``make_plant``'s plant.

    Raises
    ------
    ConfigError
        Faults on a plant other than ``actuated`` / ``mujoco``, or a bad fault field.
    """
    from triswerve.sim.factory import make_plant

    if not faults:
        return make_plant(params, name, config, dt=dt)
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
        plant = make_plant(params, name, cfg, dt=dt)
    return FaultyPlant(plant, faults, params)
