"""Small frozen value types passed between triswerve's modules.

Frames follow ROS REP-103: world frame {W}; body frame {B} with x forward, y left;
yaw counter-clockwise.  All quantities are SI.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ForwardRef, TypeAlias

import numpy as np
from numpy.typing import NDArray

from triswerve.errors import ConfigError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int_]
BoolArray = NDArray[np.bool_]

if TYPE_CHECKING:
    JsonValue: TypeAlias = (bool | int | float | str | Sequence["JsonValue"]
                            | Mapping[str, "JsonValue"] | None)
else:  # the same, with its self-reference bound to this module for typing.get_type_hints
    _JSON = ForwardRef("JsonValue", module=__name__)
    JsonValue = bool | int | float | str | Sequence[_JSON] | Mapping[str, _JSON] | None
"""A value :func:`json.dumps` writes as it is (summaries, reports, benchmark results);
read-only containers, so that a ``dict[str, float]`` or a tuple is one too."""
JsonObject: TypeAlias = dict[str, JsonValue]
"""A JSON object: what ``summary.json`` and the other reports hold."""

DEFAULT_DT = 0.01
"""The control period [s] when none is given: the default of every function that samples a
reference or builds a plant.  A run's period is its trajectory's ``dt``; plants and
trackers are built for it or checked against it
(:func:`triswerve.sim.runner.run_closed_loop`)."""


@dataclass(frozen=True)
class Pose:
    """A planar pose of the robot's centre in {W}."""

    x: float
    """Position along world x [m]."""
    y: float
    """Position along world y [m]."""
    theta: float
    """Yaw, counter-clockwise from world x [rad]."""

    def as_array(self) -> FloatArray:
        """The pose as ``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta], dtype=float)

    @classmethod
    def from_array(cls, a: FloatArray | list[float] | tuple[float, ...]) -> Pose:
        """Build a pose from ``[x, y, theta]``."""
        return cls(float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class BodyTwist:
    """The robot's velocity expressed in its body frame {B}."""

    vx: float
    """Forward velocity [m/s] in {B}."""
    vy: float
    """Leftward velocity [m/s] in {B}."""
    omega: float
    """Yaw rate [rad/s], counter-clockwise."""

    def as_array(self) -> FloatArray:
        """The twist as ``[vx, vy, omega]``."""
        return np.array([self.vx, self.vy, self.omega], dtype=float)

    @classmethod
    def from_array(cls, a: FloatArray | list[float] | tuple[float, ...]) -> BodyTwist:
        """Build a twist from ``[vx, vy, omega]``."""
        return cls(float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class ModuleStates:
    """Wheel-module states (or setpoints) of an N-module robot, in {B}."""

    speeds: FloatArray
    """Signed wheel ground speed of each module [m/s], shape (N,)."""
    angles: FloatArray
    """Steering angle of each module from body x [rad], shape (N,)."""

    def __post_init__(self) -> None:
        speeds = np.asarray(self.speeds, dtype=float).reshape(-1)
        angles = np.asarray(self.angles, dtype=float).reshape(-1)
        if speeds.shape != angles.shape:
            raise ConfigError(
                f"ModuleStates: speeds has shape {speeds.shape}, angles {angles.shape}; "
                "expected equal shapes (N,)"
            )
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "angles", angles)

    @classmethod
    def wrap(cls, speeds: FloatArray, angles: FloatArray) -> ModuleStates:
        """Wrap two fresh float64 arrays of shape (N,) as they are: no copy, no checks.

        For the per-period paths of plants and controllers, whose arrays are new and of
        the right shape by construction; the checking constructor costs several times
        more, and a 100 Hz loop builds a few of these every period.
        """
        obj = object.__new__(cls)
        object.__setattr__(obj, "speeds", speeds)
        object.__setattr__(obj, "angles", angles)
        return obj

    @property
    def n(self) -> int:
        """Number of modules."""
        return int(self.speeds.shape[0])


@dataclass(frozen=True)
class ControlCommand:
    """What a controller sends to the plant for one control period."""

    twist: BodyTwist
    """Commanded body twist in {B}, after desaturation to the wheel-speed limit.  Plants
    that act on the body (``kinematic``) apply this."""
    modules: ModuleStates
    """Module setpoints (signed speed [m/s], continuous steering angle [rad]) after the
    module logic (flip optimisation, hold at rest, steering-rate limit).  Plants that act
    on the modules (``actuated``, ``mujoco``) apply these."""


@dataclass(frozen=True)
class SolveInfo:
    """Diagnostics of one controller step; solver trouble is reported here, not raised."""

    status: str
    """``"optimal"``, or the fallback applied: ``"fallback_shifted"``, ``"fallback_stop"``."""
    horizon: int | None = None
    """Prediction horizon Np used this step [steps]; None for a tracker without one (the
    log then records 0)."""
    control_horizon: int | None = None
    """Control horizon Nc used this step [steps]; None for a tracker without one."""
    compute_time_s: float = 0.0
    """Wall time of the controller's own work this step (for the MPC: build + solve,
    before the module commands) [s]."""
    solver: str = ""
    """Name of the QP backend that produced the answer."""
    iterations: int = 0
    """Solver iterations (active-set changes or interior-point steps)."""
    extra: dict[str, float] = field(default_factory=dict)
    """Backend-specific numbers (e.g. slack value)."""

    @property
    def success(self) -> bool:
        """True when the QP was solved and its first increment applied."""
        return self.status == "optimal"
