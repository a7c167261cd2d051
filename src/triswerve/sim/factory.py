"""Build a plant by name: ``kinematic``, ``actuated`` (and ``mujoco``, imported lazily)."""

from __future__ import annotations

import importlib

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Plant
from triswerve.sim.config import PlantConfig

PLANTS: dict[str, str] = {
    "kinematic": "triswerve.sim.kinematic:KinematicPlant",
    "actuated": "triswerve.sim.actuated:ActuatedPlant",
    "mujoco": "triswerve.sim.mujoco_plant:MujocoPlant",
}
"""Plant name -> ``module:Class``; every class takes ``(params, config, dt=...)``.
Modules are imported on demand so that MuJoCo loads only when asked for."""


def make_plant(name: str, params: RobotParams, config: PlantConfig | None = None, *,
               dt: float = 0.01) -> Plant:
    """A plant of the named kind for ``params``.

    Raises
    ------
    ConfigError
        For an unknown name, or a plant whose module is not available.
    """
    if name not in PLANTS:
        raise ConfigError(f"plant '{name}': unknown; expected one of {', '.join(PLANTS)}")
    module_name, cls_name = PLANTS[name].split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        raise ConfigError(f"plant '{name}' is not available: {e}") from None
    cls = getattr(module, cls_name)
    plant: Plant = cls(params, config or PlantConfig(), dt=dt)
    return plant
