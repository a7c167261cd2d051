"""The module-level plant: servo lags, rate and acceleration limits, latency, slip.

Each module's steering angle follows its setpoint through a first-order lag (time
constant tau_s) whose rate is clipped to ``max_steer_rate``; each wheel's ground speed
follows its setpoint (saturated at ``max_wheel_speed``) through a first-order lag
(tau_d) clipped to ``max_wheel_accel``.
Commands reach the modules ``latency_steps`` control periods after they are sent.  The
body moves with the least-squares forward kinematics of the *actual* module states
(after slip), integrated exactly on SE(2) every substep; the fit's residual — how much
the wheels disagree on one rigid twist — is reported in ``PlantStep.info``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import se2_exp_step_scalar, wrap_angle
from triswerve.robot.params import RobotParams
from triswerve.sim.base import PlantStep, substep_count
from triswerve.sim.config import PlantConfig
from triswerve.sim.sensors import SensorSuite
from triswerve.types import DEFAULT_DT, BodyTwist, ControlCommand, ModuleStates, Pose


def lag_step(value: np.ndarray, target: np.ndarray, alpha: float, max_step: float) -> np.ndarray:
    """One substep of a rate-limited first-order lag.

    ``alpha = 1 - exp(-h / tau)`` is the exact lag response over the substep h (1 for no
    lag); the change is then clipped to ``max_step = rate_limit * h``.
    """
    return value + np.clip(alpha * (target - value), -max_step, max_step)


class ActuatedPlant:
    """Swerve robot with lagged, limited module servos (SPEC §6, ``actuated``).

    Parameters
    ----------
    params : RobotParams
        Geometry; ``limits`` / ``physical`` supply actuator values ``config`` leaves None.
    config : PlantConfig
        Lags, limits, latency, slip, substep and sensors.
    dt : float
        Control period [s]; a whole multiple of ``config.substep``.

    Notes
    -----
    Steering takes the short way to its setpoint (the error is wrapped to (-pi, pi]) and
    the actual angle is continuous: no jumps of 2 pi.  Choosing between delta and
    delta + pi is the module logic's job (the command), not the servo's.
    ``true_modules`` reports the wheels' own speeds (what a perfect encoder reads);
    the ground moves at ``slip_scale * speed + slip_bias``.
    """

    name = "actuated"

    def __init__(self, params: RobotParams, config: PlantConfig | None = None, *,
                 dt: float = DEFAULT_DT) -> None:
        cfg = config or PlantConfig()
        self.params = params
        self.config = cfg
        self.dt = float(dt)
        n = params.n_modules
        n_sub = substep_count(self.dt, cfg.substep, "plant.substep")
        self.n_substeps = n_sub
        h = self.dt / n_sub
        self.substep = h
        act = cfg.actuators(params)
        self.steer_time_constant = act.steer_time_constant
        self.drive_time_constant = act.drive_time_constant
        self.max_steer_rate = act.max_steer_rate
        self.max_wheel_accel = act.max_wheel_accel
        self.max_wheel_speed = act.max_wheel_speed
        self._alpha_s = _lag_alpha(h, self.steer_time_constant)
        self._alpha_d = _lag_alpha(h, self.drive_time_constant)
        self._max_dsteer = self.max_steer_rate * h
        self._max_dspeed = self.max_wheel_accel * h
        self.slip_scale = _broadcast(cfg.slip_scale, n, "plant.slip_scale")
        self.slip_bias = _broadcast(cfg.slip_bias, n, "plant.slip_bias")
        self.sensors = SensorSuite(cfg.sensors_for(self.name), n, own_rng=True)
        self._rng: np.random.Generator | None = None
        self._pose = np.zeros(3)
        self._twist = np.zeros(3)
        self._speeds = np.zeros(n)
        self._angles = np.zeros(n)
        self._pending: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self._steps = 0
        self._residual = (0.0, 0.0)

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Restart at ``initial_state`` (default the origin), at rest, modules at angle 0.

        The latency queue is filled with "hold still" setpoints.
        """
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.sensors.reset(self._rng)
        n = self.params.n_modules
        self._pose = (initial_state or Pose(0.0, 0.0, 0.0)).as_array()
        self._speeds = np.zeros(n)
        self._angles = np.zeros(n)
        self._twist = np.zeros(3)
        self._pending = deque(
            (np.zeros(n), self._angles.copy()) for _ in range(self.config.latency_steps)
        )
        self._steps = 0
        self._residual = (0.0, 0.0)
        return self._result()

    def step(self, command: ControlCommand) -> PlantStep:
        """Send ``command``; advance one period with the setpoint due now."""
        if command.modules.n != self.params.n_modules:
            raise ConfigError(f"command has {command.modules.n} modules; the robot has "
                              f"{self.params.n_modules}")
        self._pending.append((command.modules.speeds.copy(), command.modules.angles.copy()))
        set_speed, set_angle = self._pending.popleft()
        set_speed = np.clip(set_speed, -self.max_wheel_speed, self.max_wheel_speed)
        # Unwrap the setpoint next to the actual angle: the servo turns the short way.
        target_angle = self._angles + wrap_angle(set_angle - self._angles)
        v, d = self._speeds, self._angles
        x, y, th = (float(c) for c in self._pose)
        res_sum, res_max = 0.0, 0.0
        u = self._twist
        p_mat, a_mat, h = self.params.module_pinv, self.params.module_matrix, self.substep
        w = np.empty(2 * self.params.n_modules)
        for _ in range(self.n_substeps):
            d = lag_step(d, target_angle, self._alpha_s, self._max_dsteer)
            v = lag_step(v, set_speed, self._alpha_d, self._max_dspeed)
            # Least-squares forward kinematics (as robot.kinematics.forward_kinematics_many,
            # inlined: this loop is the plant's hot path).
            ground = v * self.slip_scale + self.slip_bias
            w[0::2] = ground * np.cos(d)
            w[1::2] = ground * np.sin(d)
            u = p_mat @ w
            r = math.sqrt(float(np.mean((w - a_mat @ u) ** 2)))
            x, y, th = se2_exp_step_scalar(x, y, th, float(u[0]), float(u[1]), float(u[2]), h)
            res_sum += r
            res_max = max(res_max, r)
        pose = np.array([x, y, th])
        self._speeds, self._angles, self._pose, self._twist = v, d, pose, u
        self._residual = (res_sum / self.n_substeps, res_max)
        self._steps += 1
        return self._result()

    def _result(self) -> PlantStep:
        pose = Pose.from_array(self._pose)
        twist = BodyTwist.from_array(self._twist)
        modules = ModuleStates(self._speeds.copy(), self._angles.copy())
        obs = self.sensors.measure(self._steps * self.dt, pose, twist, modules)
        return PlantStep(
            observation=obs, true_pose=pose, true_twist=twist,
            true_modules=ModuleStates(self._speeds.copy(), self._angles.copy()),
            info={"fk_residual": self._residual[0], "fk_residual_max": self._residual[1]},
        )


def _lag_alpha(h: float, tau: float) -> float:
    return 1.0 if tau <= 0.0 else -math.expm1(-h / tau)


def _broadcast(values: tuple[float, ...], n: int, where: str) -> np.ndarray:
    if len(values) == 1:
        return np.full(n, values[0])
    if len(values) != n:
        raise ConfigError(f"{where}: expected 1 or {n} values (one per module), got {len(values)}")
    return np.asarray(values, dtype=float)
