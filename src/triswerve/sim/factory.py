"""Build a plant: by registered name (``kinematic``, ``actuated``, ``mujoco``, or one of
your own), from MuJoCo :class:`~triswerve.sim.mujoco_model.ModelOptions`, or pass your
own plant through.

The registry :data:`PLANTS` is what the CLI offers as ``--plant`` choices;
:func:`register_plant` adds to it.
"""

from __future__ import annotations

import importlib
from typing import Protocol

from triswerve.errors import ConfigError
from triswerve.registry import register
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Plant
from triswerve.sim.config import PlantConfig
from triswerve.sim.mujoco_model import ModelOptions
from triswerve.types import DEFAULT_DT


class PlantFactory(Protocol):
    """Builds a plant: any plant class whose constructor takes ``(params, config, *, dt)``
    is one."""

    def __call__(self, params: RobotParams, config: PlantConfig, *, dt: float) -> Plant:
        ...


PLANTS: dict[str, str | PlantFactory] = {
    "kinematic": "triswerve.sim.kinematic:KinematicPlant",
    "actuated": "triswerve.sim.actuated:ActuatedPlant",
    "mujoco": "triswerve.sim.mujoco_plant:MujocoPlant",
}
"""Plant name -> factory, or ``"module:Class"`` for a built-in class imported on demand
(so that MuJoCo loads only when asked for).  Add to it with :func:`register_plant`."""


def register_plant(name: str, factory: PlantFactory, *, replace: bool = False) -> None:
    """Make ``name`` build plants with ``factory`` (in :func:`make_plant`, run configs'
    and the CLI's plant choices).

    Raises
    ------
    ConfigError
        ``name`` is empty, or already registered and ``replace`` is False.
    """
    register(PLANTS, "plant", name, factory, replace=replace)


def plant_names() -> tuple[str, ...]:
    """The registered plant names, in registration order."""
    return tuple(PLANTS)


def _factory(name: str) -> PlantFactory:
    if name not in PLANTS:
        raise ConfigError(f"plant '{name}': unknown; expected one of {', '.join(PLANTS)}")
    entry = PLANTS[name]
    if not isinstance(entry, str):
        return entry
    module_name, cls_name = entry.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        raise ConfigError(f"plant '{name}' is not available: {e}") from None
    cls: PlantFactory = getattr(module, cls_name)
    return cls


def make_plant(params: RobotParams, plant: str | ModelOptions | Plant,
               config: PlantConfig | None = None, *, dt: float | None = None) -> Plant:
    """A plant for ``params`` (the robot first, as in ``make_tracker``).

    Parameters
    ----------
    params : RobotParams
        The robot.
    plant : str, ModelOptions or Plant
        A registered name (:data:`PLANTS`); MuJoCo model options (a ``mujoco`` plant
        built with them); or a plant, returned as it is.
    config : PlantConfig, optional
        Settings of a built plant (default :class:`PlantConfig`); must be None with a
        plant instance (it is already configured).
    dt : float, optional
        Control period [s]: default :data:`~triswerve.types.DEFAULT_DT` for a built
        plant; for a plant instance, checked against its ``dt`` when given.

    Raises
    ------
    ConfigError
        An unknown name, a plant whose module is not available, or an instance whose
        ``dt`` differs from ``dt`` / given together with ``config``.
    """
    period = DEFAULT_DT if dt is None else dt
    if isinstance(plant, str):
        return _factory(plant)(params, config or PlantConfig(), dt=period)
    if isinstance(plant, ModelOptions):
        from triswerve.sim.mujoco_plant import MujocoPlant

        return MujocoPlant(params, config, dt=period, options=plant)
    if not (callable(getattr(plant, "reset", None)) and callable(getattr(plant, "step", None))):
        raise ConfigError(f"plant: expected a name ({', '.join(PLANTS)}), ModelOptions or a "
                          f"plant with reset() and step(), got {plant!r}")
    if config is not None:
        raise ConfigError(f"plant '{getattr(plant, 'name', type(plant).__name__)}': a plant "
                          "instance is already configured; pass config=None")
    if dt is not None and abs(plant.dt - dt) > 1e-12 * max(1.0, dt):
        raise ConfigError(f"plant dt: the plant steps {plant.dt:g} s but the control period "
                          f"is {dt:g} s")
    return plant
