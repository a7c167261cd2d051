"""The plant contract, in the Gymnasium spirit: ``reset(*, seed, initial_state)`` then
``step(command)`` once per control period.

Ground truth and what the controller may see are kept apart: the controller consumes
``PlantStep.observation``; metrics use ``PlantStep.true_pose``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

from triswerve.bounds import MAX_SUBSTEPS, check_size
from triswerve.errors import ConfigError
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose


def substep_count(period: float, step: float, field_name: str) -> int:
    """How many internal steps of ``step`` [s] make one control ``period`` [s].

    Raises ConfigError naming ``field_name`` unless the period is a whole multiple of
    the step (to 1e-9 relative) and at most :data:`~triswerve.bounds.MAX_SUBSTEPS` of
    them (a period in ms read as s would otherwise stall every step).
    """
    ratio = period / step
    check_size(ratio, MAX_SUBSTEPS, f"{field_name}: steps of {step:g} s in the control "
               f"period {period:g} s", ConfigError, "is the period in seconds?")
    n = max(1, round(ratio))
    if abs(n * step - period) > 1e-9 * period:
        raise ConfigError(f"{field_name}: the control period {period:g} s is not a whole "
                          f"multiple of {step:g} s")
    return n


@dataclass(frozen=True)
class Observation:
    """What the robot's sensors report after a control period."""

    time: float
    """Time of the measurement [s]."""
    pose: Pose | None
    """Measured pose in {W}; None when the pose update was lost (dropout)."""
    yaw_rate: float
    """Measured yaw rate, like an IMU gyro [rad/s]."""
    modules: ModuleStates
    """Module encoder readings (wheel ground speed [m/s], steering angle [rad])."""


@dataclass(frozen=True)
class PlantStep:
    """The result of one ``reset`` or ``step``."""

    observation: Observation
    """What the controller is allowed to see."""
    true_pose: Pose
    """Ground-truth pose in {W}."""
    true_twist: BodyTwist
    """Ground-truth body twist."""
    true_modules: ModuleStates
    """Ground-truth module states."""
    terminated: bool = False
    """The plant cannot continue (e.g. the robot left the simulated world)."""
    info: dict[str, float] = field(default_factory=dict)
    """Plant-specific diagnostics (slip, fault flags, ...)."""


class Plant(Protocol):
    """A simulated robot stepped at the control period ``dt``."""

    dt: float
    """Control period [s]."""

    def reset(self, *, seed: int | None = None, initial_state: Pose | None = None) -> PlantStep:
        """Restart the plant; all randomness comes from one generator seeded here."""
        ...

    def step(self, command: ControlCommand) -> PlantStep:
        """Apply ``command`` for one control period."""
        ...
