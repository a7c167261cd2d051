"""A Gymnasium trajectory-tracking environment over any triswerve plant and reference.

One step is one control period ``dt`` of the reference.

**Action**, one of two kinds (``action=``):

- ``"twist"`` (default, ``Box(-1, 1, (3,))``): the body twist as fractions of the
  robot's limits, ``[vx / v_max, vy / v_max, omega / omega_max]``
  (``limits.max_body_speed``, ``limits.max_yaw_rate``).  triswerve's module logic
  (:class:`~triswerve.robot.modules.ModuleCommander`: inverse kinematics, flip
  optimisation, steering-rate and wheel limits) turns it into module set points, so the
  same action drives the kinematic, actuated and MuJoCo plants.
- ``"modules"`` (``Box(-1, 1, (2 N,))``, N modules): the module set points themselves,
  ``[v_1 / v_wmax, ..., v_N / v_wmax, delta_1 / pi, ..., delta_N / pi]``, wheel speeds
  as fractions of ``limits.max_wheel_speed`` and steering angles in {B} as fractions of
  pi, sent to the plant directly (no module logic: the policy chooses flips; the plants
  turn a module the short way and apply their own rate limits).  The command's body
  twist, which the kinematic plant integrates, is the least-squares forward kinematics
  of the set points.

**Observation** (``Box(-inf, inf, (6 + 3 P,))``, float64), all in the frame of the
current reference pose:

- the tracking error ``[e_along, e_lateral, e_heading]`` of the pose the robot measures
  (dead-reckoned when a measurement is missing, as in :func:`~triswerve.sim.runner.
  run_closed_loop`) [m, m, rad];
- the reference body twist at this step ``[vx, vy, omega]`` [m/s, m/s, rad/s];
- the reference preview: the reference poses ``stride``, 2 ``stride``, ... P ``stride``
  steps ahead, each ``[dx, dy, dtheta]`` relative to the current reference pose (the last
  reference pose past the end).

**Reward** per step, with the true pose's error after the step (e_along, e_lateral,
e_heading) and the commanded body twist's departure from the reference twist (``a``:
the action's twist as fractions of the limits; with ``"modules"`` the forward kinematics
of the set points):

    r = -[(e_along^2 + e_lateral^2) / s_pos^2 + e_heading^2 / s_head^2
          + c_u * |a - a_ref|^2]

``s_pos = 0.05 m`` and ``s_head = 0.1 rad`` (``position_scale``, ``heading_scale``) make
an error of that size cost 1 per step; ``c_u = 0.01`` (``action_cost``), with ``a_ref``
the reference twist as a fraction of the limits.  Maximum 0.

**Episode**: starts at the reference's first pose moved by a uniform random offset
within ``±initial_offset`` (in the reference start frame); *terminated* when the true
position is more than ``max_deviation_m`` from the reference pose or the plant stops
(safety stop, tip-over); *truncated* at the reference's last sample.
``reset(seed=...)`` seeds both the offset and the plant's noise: the same seed and the
same actions give the same episode.
"""

from __future__ import annotations

import math
from typing import Literal, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from triswerve.control.base import Tracker
from triswerve.errors import ConfigError
from triswerve.geometry import wrap_angle
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import forward_kinematics_many
from triswerve.robot.modules import ModuleCommander
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Plant, PlantStep
from triswerve.sim.config import PlantConfig
from triswerve.sim.factory import make_plant
from triswerve.sim.runner import estimate_pose, initial_pose
from triswerve.types import BodyTwist, ControlCommand, FloatArray, ModuleStates, Pose

ActionKind = Literal["twist", "modules"]
"""What an action sets: the body twist, or the module set points (module docstring)."""


def _relative(ref: FloatArray, poses: FloatArray) -> FloatArray:
    """Poses (K, 3) in the frame of the reference pose ``ref`` (3,)."""
    c, s = math.cos(ref[2]), math.sin(ref[2])
    d = poses[:, :2] - ref[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                            wrap_angle(poses[:, 2] - ref[2])])


class TrackingEnv(gym.Env[FloatArray, FloatArray]):
    """Track ``reference`` on ``plant`` (see the module docstring for spaces and reward).

    Parameters
    ----------
    params : RobotParams
        The robot (limits scale the action).
    reference : Trajectory
        What to track; its ``dt`` is the step.
    plant : str or Plant
        A plant name (``kinematic``, ``actuated``, ``mujoco``) or your own plant.
    plant_config : PlantConfig, optional
        Settings of a named plant.
    action : {"twist", "modules"}
        What an action sets (module docstring).
    preview, stride : int
        Number of previewed reference poses, and steps between them.
    initial_offset : (dx, dy, dtheta)
        Half-widths of the uniform start offset [m, m, rad].
    max_deviation_m : float
        Position error that ends the episode [m].
    position_scale, heading_scale, action_cost
        Reward scales (module docstring).
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's class attribute

    def __init__(self, params: RobotParams, reference: Trajectory, *,
                 plant: str | Plant = "kinematic", plant_config: PlantConfig | None = None,
                 action: ActionKind = "twist", preview: int = 10, stride: int = 5,
                 initial_offset: tuple[float, float, float] = (0.05, 0.05, 0.1),
                 max_deviation_m: float = 0.5, position_scale: float = 0.05,
                 heading_scale: float = 0.1, action_cost: float = 0.01) -> None:
        if action not in ("twist", "modules"):
            raise ConfigError(f"action: expected 'twist' or 'modules', got {action!r}")
        if preview < 0 or stride < 1:
            raise ConfigError(f"preview >= 0 and stride >= 1 expected, got {preview}, {stride}")
        if not (max_deviation_m > 0 and position_scale > 0 and heading_scale > 0
                and action_cost >= 0):
            raise ConfigError("max_deviation_m, position_scale, heading_scale > 0 and "
                              "action_cost >= 0 expected")
        self.params = params
        self.reference = reference
        self.plant: Plant = make_plant(params, plant, plant_config, dt=reference.dt)
        self.action: ActionKind = action
        self.preview, self.stride = int(preview), int(stride)
        self.initial_offset = np.asarray(initial_offset, dtype=float)
        self.max_deviation_m = float(max_deviation_m)
        self.position_scale, self.heading_scale = float(position_scale), float(heading_scale)
        self.action_cost = float(action_cost)
        lim = params.limits
        self.scale = np.array([lim.max_body_speed, lim.max_body_speed, lim.max_yaw_rate])
        n = params.n_modules
        self.module_scale = np.concatenate([np.full(n, lim.max_wheel_speed),
                                            np.full(n, math.pi)])
        """Set points per unit action in ``"modules"`` mode [m/s, ..., rad, ...]."""
        size = 3 if action == "twist" else 2 * n
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(6 + 3 * self.preview,),
                                            dtype=np.float64)
        self.commander = ModuleCommander(params, dt=reference.dt)
        self.k = 0
        self.estimate = Pose(*reference.states[0])
        self._step: PlantStep | None = None

    # -- Gymnasium API ------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, object] | None = None
              ) -> tuple[FloatArray, dict[str, object]]:
        super().reset(seed=seed)
        offset = self.np_random.uniform(-self.initial_offset, self.initial_offset)
        start = initial_pose(self.reference, offset.tolist())
        plant_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._step = self.plant.reset(seed=plant_seed, initial_state=start)
        self.commander.reset()
        self.k = 0
        self.estimate, _ = estimate_pose(self._step.observation, start, self.params,
                                         self.reference.dt)
        return self._observation(), self._info()

    def step(self, action: FloatArray
             ) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, object]]:
        if self._step is None:
            raise RuntimeError("TrackingEnv.step before reset")
        a_ref = self.reference.controls[self.k] / self.scale
        command, a = self._command(np.asarray(action, dtype=float))
        self._step = self.plant.step(command)
        self.k += 1
        self.estimate, _ = estimate_pose(self._step.observation, self.estimate, self.params,
                                         self.reference.dt)
        err = self._true_error()
        reward = -(float(err[0] ** 2 + err[1] ** 2) / self.position_scale**2
                   + float(err[2] ** 2) / self.heading_scale**2
                   + self.action_cost * float(np.sum((a - a_ref) ** 2)))
        terminated = bool(self._step.terminated or math.hypot(err[0], err[1])
                          > self.max_deviation_m)
        truncated = not terminated and self.k >= len(self.reference) - 1
        return self._observation(), reward, terminated, truncated, self._info()

    # -- pieces -------------------------------------------------------------------
    def _command(self, action: FloatArray) -> tuple[ControlCommand, FloatArray]:
        """The plant command of an action, and its body twist as fractions of the
        limits (for the action cost)."""
        a = np.clip(action.reshape(self.action_space.shape), -1.0, 1.0)
        if self.action == "twist":
            return self.commander.command(a * self.scale), a
        n = self.params.n_modules
        set_points = a * self.module_scale
        speeds, angles = set_points[:n], set_points[n:]
        twist, _ = forward_kinematics_many(self.params, speeds, angles)
        command = ControlCommand(BodyTwist.from_array(twist), ModuleStates(speeds, angles))
        return command, twist / self.scale

    def _true_error(self) -> FloatArray:
        assert self._step is not None
        true = self._step.true_pose.as_array()[None, :]
        return _relative(self.reference.states[self.k], true)[0]

    def _observation(self) -> FloatArray:
        ref = self.reference
        k = self.k
        err = _relative(ref.states[k], self.estimate.as_array()[None, :])[0]
        ahead = np.minimum(k + self.stride * np.arange(1, self.preview + 1), len(ref) - 1)
        prev = _relative(ref.states[k], ref.states[ahead]).reshape(-1)
        return np.concatenate([err, ref.controls[k], prev]).astype(np.float64)

    def _info(self) -> dict[str, object]:
        assert self._step is not None
        err = self._true_error()
        return {"k": self.k, "t": float(self.reference.t[self.k]),
                "true_pose": self._step.true_pose.as_array(),
                "lateral_error_m": float(err[1]), "heading_error_rad": float(err[2])}


class TrackerPolicy:
    """A triswerve tracker as a policy for :class:`TrackingEnv` (the baseline).

    Call :meth:`reset` after each ``env.reset``; :meth:`__call__` gives the action for
    the environment's step and measured pose: the tracker's body-twist command as
    fractions of the limits (``action="twist"``), or its module set points as fractions
    of the wheel-speed limit and of pi, angles wrapped to [-pi, pi] (``"modules"``).
    """

    def __init__(self, tracker: Tracker) -> None:
        self.tracker = tracker

    def reset(self, env: TrackingEnv) -> None:
        """Start the tracker on the environment's reference from its current estimate."""
        self.tracker.reset(env.reference, env.estimate)

    def __call__(self, env: TrackingEnv) -> FloatArray:
        cmd, _ = self.tracker.compute(env.k, env.estimate)
        if env.action == "modules":
            m = cmd.modules
            u = np.concatenate([m.speeds, wrap_angle(m.angles)]) / env.module_scale
        else:
            u = np.array([cmd.twist.vx, cmd.twist.vy, cmd.twist.omega]) / env.scale
        return np.clip(u, -1.0, 1.0)
