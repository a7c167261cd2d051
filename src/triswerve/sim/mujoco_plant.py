"""The physics plant: the robot simulated by MuJoCo, stepped at the control period.

The model comes from :func:`triswerve.sim.mujoco_model.build_mjcf` (settings of SPEC
§6).  Each control period the plant takes the module set points of the command, applies
the steering-rate and wheel-acceleration limits to them, and advances MuJoCo
``dt / timestep`` steps.  Ground truth (pose, body twist, module states) is read from the
simulation; the controller sees only what :class:`~triswerve.sim.sensors.SensorSuite`
makes of it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import ConfigError
from triswerve.geometry import wrap_angle_scalar, yaw_from_unit_quaternion_scalar
from triswerve.robot.kinematics import fk_residual_scalar
from triswerve.robot.params import RobotParams
from triswerve.sim.base import PlantStep, substep_count
from triswerve.sim.config import PlantConfig
from triswerve.sim.mujoco_model import ModelOptions, RobotModel, compile_model, import_mujoco
from triswerve.sim.sensors import SensorSuite
from triswerve.types import DEFAULT_DT, BodyTwist, ControlCommand, FloatArray, ModuleStates, Pose

SETTLE_TIME = 0.1
"""Time the robot is left to settle on its wheels at reset [s] (then re-placed)."""
TIP_LIMIT = 0.6
"""Roll or pitch beyond which the run is ``terminated`` (the robot fell over) [rad]."""




class MujocoPlant:
    """Swerve robot simulated by MuJoCo (SPEC §6, ``mujoco``).

    Parameters
    ----------
    params : RobotParams
        The robot: geometry, masses, friction, servo lags, limits.
    config : PlantConfig, optional
        ``latency_steps``, the actuator overrides (``steer_time_constant``,
        ``drive_time_constant``, ``max_steer_rate``, ``max_wheel_accel``) and
        ``sensors`` (default: the noisy :class:`~triswerve.sim.config.SensorConfig`).
        ``substep`` and the slip fields belong to the ``actuated`` plant and are ignored:
        here slip is physics.
    dt : float
        Control period [s]; a whole multiple of ``options.timestep``.
    options : ModelOptions, optional
        Physics time step (default 2 ms) and model extras (payload).

    Notes
    -----
    - Steering: the set point is unwrapped next to the previous one (the short way;
      choosing delta or delta + pi is the module logic's job) and moves at most
      ``max_steer_rate * dt`` per period; the hinge follows it with the servo's
      first-order lag (``steer_time_constant``).
      Reported steering angles are the hinge angles, continuous (not wrapped).
    - Drive: the wheel-speed set point moves at most ``max_wheel_accel * dt`` per period,
      then passes through the drive filter (``drive_time_constant``).
    - ``true_modules.speeds`` is the wheel rim speed (angular rate times radius), what a
      perfect motor encoder reads; ``info["slip_max"]`` is the largest difference
      between a wheel's rim velocity and the ground velocity of its module [m/s].
    - Time constants of 0 (PlantConfig: "no lag") are raised to two physics steps: a
      physical servo needs some bandwidth limit to stay stable.
    """

    name = "mujoco"

    def __init__(self, params: RobotParams, config: PlantConfig | None = None, *,
                 dt: float = DEFAULT_DT, options: ModelOptions | None = None) -> None:
        cfg = config or PlantConfig()
        opt = options or ModelOptions()
        self.config = cfg
        self.options = opt
        self.dt = float(dt)
        self.n_substeps = substep_count(self.dt, opt.timestep, "mujoco.timestep")
        ph = params.physical
        floor_tau = 2.0 * opt.timestep
        act = cfg.actuators(params)
        steer_tau, drive_tau = act.steer_time_constant, act.drive_time_constant
        # The model's servos are generated from params.physical: fold the overrides in.
        self.params = replace(params, physical=replace(
            ph, steer_time_constant=max(steer_tau, floor_tau),
            drive_time_constant=max(drive_tau, floor_tau)))
        self.max_steer_rate = act.max_steer_rate
        self.max_wheel_accel = act.max_wheel_accel
        self.robot: RobotModel = compile_model(self.params, opt)
        self._mj = import_mujoco()
        self.model = self.robot.model
        self.data = self._mj.MjData(self.model)
        n = params.n_modules
        self.sensors = SensorSuite(cfg.sensors_for(self.name), n, own_rng=True)
        self._rng: np.random.Generator | None = None
        self._base_friction = self.model.geom_friction[self.robot.wheel_geoms, 0].copy()
        self._pending: deque[tuple[list[float], list[float]]] = deque()
        self._speed_set = [0.0] * n
        self._steer_set = [0.0] * n
        self._steps = 0
        self._theta = 0.0
        self._last: PlantStep | None = None
        self._diverged = False
        self._settled: tuple[float, FloatArray] | None = None
        self._max_dsteer = self.max_steer_rate * self.dt
        self._max_dspeed = self.max_wheel_accel * self.dt
        self._inv_radius = 1.0 / params.wheel_radius
        # Python-side copies for the per-period reads of step and _result.
        self._n = int(params.n_modules)
        self._radius = float(params.wheel_radius)
        self._positions = [(float(x), float(y)) for x, y in params.module_positions]
        self._drive_qvel = self.robot.drive_qvel.tolist()
        self._steer_qpos = self.robot.steer_qpos.tolist()
        self._chassis = int(self.robot.chassis_body)
        self._steer_act = self.robot.steer_act.tolist()
        self._drive_act = self.robot.drive_act.tolist()
        # Each actuator's place in [steer set points..., drive set points...]: one write
        # of the whole ctrl vector per period instead of two fancy-indexed ones.
        slot = dict(zip(self._steer_act + self._drive_act, range(2 * n), strict=True))
        if sorted(slot) != list(range(self.model.nu)):
            raise ConfigError(f"mujoco model: expected {2 * n} actuators (a steering and a "
                              f"drive servo per module), got {self.model.nu}")
        self._ctrl_slot = [slot[i] for i in range(self.model.nu)]
        self._pinv_rows = [tuple(r) for r in params.module_pinv.tolist()]
        self._bind_views()

    def _bind_views(self) -> None:
        """Keep views into ``self.data``'s arrays: MjData allocates them once, and the
        per-period reads then skip the binding's attribute lookups."""
        d = self.data
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._xmat = d.xmat[self._chassis]  # row-major 3x3 rotation of the chassis

    # -- hooks used by faults ------------------------------------------------------
    @property
    def wheel_friction(self) -> FloatArray:
        """Current wheel-floor friction coefficient of each wheel [-], shape (N,)."""
        return self.model.geom_friction[self.robot.wheel_geoms, 0].copy()

    def set_wheel_friction(self, mu: ArrayLike) -> None:
        """Set each wheel's floor friction [-] (scalar or (N,)); effective next step.

        The wheel geoms have contact priority over the floor, so their friction is the
        contact's.
        """
        m = np.broadcast_to(np.asarray(mu, dtype=float), (self.params.n_modules,))
        if not np.all(np.isfinite(m)) or np.any(m < 0):
            raise ConfigError(f"wheel friction: expected finite numbers >= 0, got {m.tolist()}")
        self.model.geom_friction[self.robot.wheel_geoms, 0] = m

    def module_world_positions(self) -> FloatArray:
        """World (x, y) of each wheel's centre [m], shape (N, 2)."""
        return self.data.xpos[self.robot.wheel_bodies, :2].copy()

    # -- Plant contract ------------------------------------------------------------
    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Restart at ``initial_state`` (default the origin), at rest, modules at angle 0.

        The robot is left to settle on its wheels for ``SETTLE_TIME`` (once per plant),
        then put exactly at ``initial_state`` at rest with the settled height and tilt,
        so the run starts on compressed contacts.
        """
        mj = self._mj
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.sensors.reset(self._rng)
        n = self.params.n_modules
        start = initial_state or Pose(0.0, 0.0, 0.0)
        m, d = self.model, self.data
        m.geom_friction[self.robot.wheel_geoms, 0] = self._base_friction
        if self._settled is None:
            # The settled height and tilt depend only on the model: find them once.
            mj.mj_resetData(m, d)
            self._place(Pose(0.0, 0.0, 0.0))
            d.ctrl[:] = 0.0
            mj.mj_step(m, d, nstep=max(1, round(SETTLE_TIME / m.opt.timestep)))
            quat = d.qpos[3:7].copy()
            self._settled = (float(d.qpos[2]),
                             _quat_mul(_yaw_quat(-_yaw_of(quat)), quat))
        z, tilt = self._settled
        # Keep the settled height and tilt; put the robot at the requested planar pose.
        mj.mj_resetData(m, d)
        d.qpos[0:2] = start.x, start.y
        d.qpos[2] = z
        d.qpos[3:7] = _quat_mul(_yaw_quat(start.theta), tilt)
        mj.mj_forward(m, d)
        self._theta = float(start.theta)
        self._pending = deque(
            ([0.0] * n, [0.0] * n) for _ in range(self.config.latency_steps)
        )
        self._speed_set = [0.0] * n
        self._steer_set = [0.0] * n
        self._steps = 0
        self._diverged = False
        self._last = None
        return self._result()

    def step(self, command: ControlCommand) -> PlantStep:
        """Send ``command``; advance one period with the set point due now."""
        mods = command.modules
        n = self._n
        if mods.speeds.shape[0] != n:
            raise ConfigError(f"command has {mods.n} modules; the robot has {n}")
        if self._last is not None and self._last.terminated:
            return self._last
        # Set points as plain floats (``tolist`` copies): a few modules' worth of
        # arithmetic is cheaper in Python than in numpy calls, every period.
        self._pending.append((mods.speeds.tolist(), mods.angles.tolist()))
        set_speed, set_angle = self._pending.popleft()
        self._steer_set, self._speed_set, ctrl = _limit_set_points(
            set_speed, set_angle, self._steer_set, self._speed_set, self._max_dsteer,
            self._max_dspeed, self._inv_radius)
        self._ctrl[:] = [ctrl[i] for i in self._ctrl_slot]
        # Physics substeps share one control vector: one call, MuJoCo loops in C.
        self._mj.mj_step(self.model, self.data, nstep=self.n_substeps)
        self._steps += 1
        return self._result()

    # -- internals -----------------------------------------------------------------
    def _place(self, pose: Pose) -> None:
        d = self.data
        d.qpos[0:3] = pose.x, pose.y, self.robot.ride_height
        d.qpos[3:7] = _yaw_quat(pose.theta)
        d.qvel[:] = 0.0

    def _result(self) -> PlantStep:
        # Runs every period: plain Python floats from one ``tolist`` per array are
        # cheaper here than numpy operations on arrays of 3 to 16 numbers.
        qpos = self._qpos.tolist()
        qvel = self._qvel.tolist()
        if not math.isfinite(sum(qpos) + sum(qvel)):  # NaN / inf propagate into the sum
            if self._last is not None:
                # Keep the last good truth and stop: the controller must not see NaN.
                self._diverged = True
                last = self._last
                self._last = PlantStep(last.observation, last.true_pose, last.true_twist,
                                       last.true_modules, terminated=True,
                                       info={**last.info, "diverged": 1.0})
                return self._last
        qw, qx, qy, qz = qpos[3:7]
        yaw = yaw_from_unit_quaternion_scalar(qx, qy, qz, qw)
        # Continuous heading: unwrap the yaw next to the previous one.
        self._theta += (yaw - self._theta + math.pi) % (2.0 * math.pi) - math.pi
        pose = Pose(qpos[0], qpos[1], self._theta)
        # MuJoCo's semi-implicit step computed qvel from the forces at the configuration
        # of the substep's start, whose orientation d.xmat still holds: expressing the
        # velocity in that frame is what the wheels produced (the end-of-step heading is
        # omega * timestep further on and would tilt the twist by that angle).
        rot = self._xmat.tolist()  # row-major 3x3
        c, s = rot[0], rot[3]
        norm = math.hypot(c, s)
        c, s = c / norm, s / norm
        vwx, vwy = qvel[0], qvel[1]
        # Free-joint angular velocity is in the body frame: the world yaw rate is the
        # third row of R times it.
        omega = rot[6] * qvel[3] + rot[7] * qvel[4] + rot[8] * qvel[5]
        vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy
        twist = BodyTwist(vx, vy, omega)
        radius = self._radius
        speeds = [qvel[i] * radius for i in self._drive_qvel]
        angles = [qpos[i] for i in self._steer_qpos]
        # Slip: rim velocity of each wheel vs. the ground velocity of its module point.
        rim: list[float] = []
        slip_max = slip_sum = 0.0
        for v, a, (mx, my) in zip(speeds, angles, self._positions, strict=True):
            rx, ry = v * math.cos(a), v * math.sin(a)
            slip = math.hypot(rx - (vx - omega * my), ry - (vy + omega * mx))
            if slip > slip_max:
                slip_max = slip
            slip_sum += slip
            rim += (rx, ry)
        resid = fk_residual_scalar(self._pinv_rows, self._positions, rim)
        # The chassis z axis's world z component is cos(tilt).
        tilt = math.acos(max(-1.0, min(1.0, rot[8])))
        modules = ModuleStates.wrap(np.array(speeds), np.array(angles))
        # The sensor model returns new arrays (truth + noise), so nothing is shared.
        obs = self.sensors.measure(self._steps * self.dt, pose, twist, modules)
        self._last = PlantStep(
            observation=obs, true_pose=pose, true_twist=twist,
            true_modules=modules, terminated=tilt > TIP_LIMIT,
            info={"fk_residual": resid, "slip_max": slip_max,
                  "slip_mean": slip_sum / len(speeds), "tilt": tilt,
                  "contacts": float(self.data.ncon)},
        )
        return self._last


def _limit_set_points(speeds: list[float], angles: list[float], steer_prev: list[float],
                      speed_prev: list[float], max_dsteer: float, max_dspeed: float,
                      inv_radius: float) -> tuple[list[float], list[float], list[float]]:
    """The servo inputs of one period from the set points due now, on plain floats.

    Returns the new steering and wheel-speed set points and the control vector
    ``steering angles + wheel rates`` (rim speed / radius).  A non-finite set point is
    not a command: that wheel stops, that module holds its angle.  The steering set point
    is unwrapped next to the previous one (the servo turns the short way), then both are
    rate limited: they move at most ``max_dsteer`` / ``max_dspeed`` per period.
    """
    steer: list[float] = []
    speed: list[float] = []
    for v, a, a_prev, v_prev in zip(speeds, angles, steer_prev, speed_prev, strict=True):
        if not math.isfinite(a):
            a = a_prev
        if not math.isfinite(v):
            v = 0.0
        # Clamps written as comparisons: cheaper than min(max(...)) calls, the same
        # numbers for finite values.
        da = wrap_angle_scalar(a - a_prev)
        dv = v - v_prev
        steer.append(a_prev + (da if -max_dsteer <= da <= max_dsteer
                               else (max_dsteer if da > 0.0 else -max_dsteer)))
        speed.append(v_prev + (dv if -max_dspeed <= dv <= max_dspeed
                               else (max_dspeed if dv > 0.0 else -max_dspeed)))
    return steer, speed, steer + [v * inv_radius for v in speed]


def _yaw_of(q: ArrayLike) -> float:
    """Yaw [rad] of a MuJoCo unit quaternion ``[w, x, y, z]``."""
    w, x, y, z = (float(v) for v in np.asarray(q, dtype=float)[:4])
    return yaw_from_unit_quaternion_scalar(x, y, z, w)


def _yaw_quat(theta: float) -> FloatArray:
    return np.array([math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])


def _quat_mul(a: ArrayLike, b: ArrayLike) -> FloatArray:
    w1, x1, y1, z1 = np.asarray(a, dtype=float)
    w2, x2, y2, z2 = np.asarray(b, dtype=float)
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])
