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
        self.sensors = SensorSuite(self.config.sensors_for(self.name), params.n_modules,
                                   own_rng=True)
        self._rng: np.random.Generator | None = None
        # Plain floats and immutable values: the per-period path makes no numpy calls
        # on 3-vectors (they cost more than the arithmetic).
        self._pose = Pose(0.0, 0.0, 0.0)
        self._twist = BodyTwist(0.0, 0.0, 0.0)
        self._modules = ModuleStates(np.zeros(params.n_modules), np.zeros(params.n_modules))
        self._time = 0.0
        self._steps = 0

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Restart at ``initial_state`` (default the origin), at rest, modules at angle 0."""
        # Gymnasium semantics: a seed reseeds; no seed keeps the running generator.
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.sensors.reset(self._rng)
        self._pose = Pose.from_array((initial_state or Pose(0.0, 0.0, 0.0)).as_array())
        self._twist = BodyTwist(0.0, 0.0, 0.0)
        n = self.params.n_modules
        self._modules = ModuleStates(np.zeros(n), np.zeros(n))
        self._steps = 0
        self._time = 0.0
        return self._result()

    def step(self, command: ControlCommand) -> PlantStep:
        """Move for one period with ``command.twist``."""
        tw = command.twist
        vx, vy, om = float(tw.vx), float(tw.vy), float(tw.omega)
        p = self._pose
        self._pose = Pose(*se2_exp_step_scalar(p.x, p.y, p.theta, vx, vy, om, self.dt))
        self._twist = BodyTwist(vx, vy, om)
        mods = command.modules
        # The plant's own copy: the caller may reuse the command's arrays.
        self._modules = ModuleStates.wrap(mods.speeds.copy(), mods.angles.copy())
        self._steps += 1
        self._time = self._steps * self.dt
        return self._result()

    def _result(self) -> PlantStep:
        # Pose and BodyTwist are frozen: sharing them is safe.  The truth's module arrays
        # are copies of the plant's (the sensors return new ones), so no caller can reach
        # the plant's state or the observation through them.
        mods = self._modules
        obs = self.sensors.measure(self._time, self._pose, self._twist, mods)
        true_mod = ModuleStates.wrap(mods.speeds.copy(), mods.angles.copy())
        return PlantStep(observation=obs, true_pose=self._pose, true_twist=self._twist,
                         true_modules=true_mod, info={"fk_residual": 0.0})
