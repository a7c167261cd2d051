"""The ideal plant: the commanded body twist, integrated exactly (no lag, no limits)."""

from __future__ import annotations

import numpy as np

from triswerve.geometry import se2_exp_step_scalar
from triswerve.robot.params import RobotParams
from triswerve.sim.base import PlantStep
from triswerve.sim.config import PlantConfig
from triswerve.sim.sensors import SensorSuite
from triswerve.types import DEFAULT_DT, BodyTwist, ControlCommand, ModuleStates, Pose


class KinematicPlant:
    """X_dot = R(theta) u with u the command's twist, held for one period, integrated
    exactly on SE(2) (:func:`triswerve.geometry.se2_exp_step_scalar`).

    The modules take their setpoints instantly.  Sensors follow
    ``config.sensors_for("kinematic")`` (ideal unless configured).

    Parameters
    ----------
    params : RobotParams
        The robot (module count for the encoder readings).
    config : PlantConfig
        Only ``sensors`` is used.
    dt : float
        Control period [s].
    """

    name = "kinematic"

    def __init__(self, params: RobotParams, config: PlantConfig | None = None, *,
                 dt: float = DEFAULT_DT) -> None:
        self.params = params
        self.config = config or PlantConfig()
        self.dt = float(dt)
        self.sensors = SensorSuite(self.config.sensors_for(self.name), params.n_modules)
        self._rng: np.random.Generator | None = None
        self._pose = np.zeros(3)
        self._twist = np.zeros(3)
        self._modules = ModuleStates(np.zeros(params.n_modules), np.zeros(params.n_modules))
        self._time = 0.0
        self._steps = 0

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Restart at ``initial_state`` (default the origin), at rest, modules at angle 0."""
        # Gymnasium semantics: a seed reseeds; no seed keeps the running generator.
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.sensors.reset(self._rng)
        self._pose = (initial_state or Pose(0.0, 0.0, 0.0)).as_array()
        self._twist = np.zeros(3)
        n = self.params.n_modules
        self._modules = ModuleStates(np.zeros(n), np.zeros(n))
        self._steps = 0
        self._time = 0.0
        return self._result()

    def step(self, command: ControlCommand) -> PlantStep:
        """Move for one period with ``command.twist``."""
        tw = command.twist
        u = np.array((tw.vx, tw.vy, tw.omega))
        x, y, th = self._pose.tolist()
        self._pose = np.array(se2_exp_step_scalar(x, y, th, tw.vx, tw.vy, tw.omega, self.dt))
        self._twist = u
        self._modules = ModuleStates(command.modules.speeds.copy(), command.modules.angles.copy())
        self._steps += 1
        self._time = self._steps * self.dt
        return self._result()

    def _result(self) -> PlantStep:
        pose = Pose.from_array(self._pose)
        twist = BodyTwist.from_array(self._twist)
        obs = self.sensors.measure(self._time, pose, twist, self._modules)
        true_mod = ModuleStates(self._modules.speeds.copy(), self._modules.angles.copy())
        return PlantStep(observation=obs, true_pose=pose, true_twist=twist,
                         true_modules=true_mod, info={"fk_residual": 0.0})
