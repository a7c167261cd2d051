"""The time-parametrised reference a tracker follows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from triswerve.errors import TrajectoryError
from triswerve.types import FloatArray
from triswerve.validation import number


@dataclass(frozen=True)
class Trajectory:
    """Reference states and controls sampled every ``dt`` seconds.

    The controls are consistent with the discrete model: holding ``controls[k]`` (a body
    twist) for ``dt`` takes ``states[k]`` exactly to ``states[k + 1]``
    (:func:`triswerve.geometry.se2_exp_step`).  The last control is the twist at the end
    of the trajectory (normally zero: the robot stops).
    """

    t: FloatArray
    """Sample times [s], shape (K,), uniformly spaced by ``dt`` from 0."""
    states: FloatArray
    """Reference poses [x, y, theta] in {W} [m, m, rad], shape (K, 3); theta continuous
    (not wrapped)."""
    controls: FloatArray
    """Reference body twists [vx, vy, omega] in {B} [m/s, m/s, rad/s], shape (K, 3)."""
    kappa: FloatArray
    """Signed curvature of the path at each sample [1/m], shape (K,)."""
    s: FloatArray
    """Arc length along the path at each sample [m], shape (K,)."""
    dt: float
    """Sample period [s] (the control period)."""
    name: str = "trajectory"
    """Where it came from (built-in name or file)."""

    def __post_init__(self) -> None:
        period = number(self.dt, "Trajectory.dt", error=TrajectoryError, minimum=0.0,
                        strict=True)
        object.__setattr__(self, "dt", period)
        k = self.t.shape[0]
        for name, shape in (("states", (k, 3)), ("controls", (k, 3)), ("kappa", (k,)), ("s", (k,))):
            a = getattr(self, name)
            if a.shape != shape:
                raise TrajectoryError(f"Trajectory.{name}: expected shape {shape}, got {a.shape}")
        for name in ("t", "states", "controls", "kappa", "s"):
            a = np.asarray(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    @property
    def speed(self) -> FloatArray:
        """Translational speed |(vx, vy)| at each sample [m/s], shape (K,)."""
        return np.hypot(self.controls[:, 0], self.controls[:, 1])
