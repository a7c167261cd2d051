"""Robot parameters: module layout, wheel, footprint, limits and physical properties.

A robot is N >= 2 steerable, driven wheel modules at arbitrary positions in {B}.  The
default is the paper's 3-module robot (Xu et al. 2025); a 4-module square swerve is the
second built-in.  Robots load from TOML (see ``robots/*.toml`` in the package data and
README) and are validated on construction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any, cast

import numpy as np

from triswerve.errors import ConfigError
from triswerve.io import read_named_document
from triswerve.types import FloatArray
from triswerve.validation import (
    convex_polygon_ccw,
    distance_outside,
    known_keys,
    number,
    number_array,
    text,
)


def _require_positive_numbers(obj: Any, section: str) -> None:
    """Check that every field of a frozen dataclass is a positive finite number (stored
    as float); the error names ``section.field``."""
    for f in fields(obj):
        v = number(getattr(obj, f.name), f"{section}.{f.name}", minimum=0.0, strict=True)
        object.__setattr__(obj, f.name, v)


@dataclass(frozen=True)
class Limits:
    """Actuator and motion limits.  Defaults are the paper robot's (justified inline)."""

    max_body_speed: float = 1.5
    """Translational speed limit of the body [m/s]; the paper's robot."""
    max_yaw_rate: float = 4.0
    """Yaw-rate limit [rad/s]; 4 rad/s at L = 0.15 m is 0.6 m/s of wheel speed."""
    max_body_accel: float = 2.0
    """Translational acceleration limit [m/s^2]; 0.02 m/s per 10 ms period, well inside
    rubber-on-plywood traction (mu = 0.8 gives 7.8 m/s^2; MuJoCo wheels slide past ~5)."""
    max_yaw_accel: float = 10.0
    """Yaw acceleration limit [rad/s^2]; 1.5 m/s^2 of tangential wheel acceleration at L."""
    max_wheel_speed: float = 2.0
    """Wheel ground-speed limit [m/s]; 57 rad/s (545 rpm) of the 35 mm wheel, enough for
    full body speed plus most of the yaw rate before desaturation scales the twist."""
    max_wheel_accel: float = 3.0
    """Wheel ground-acceleration limit [m/s^2]; below the ~5 m/s^2 where wheels slide."""
    max_steer_rate: float = 10.0
    """Steering-rate limit [rad/s]; a 180-degree flip takes 0.31 s, typical of swerve
    steering motors."""
    max_lateral_accel: float = 2.0
    """Centripetal acceleration allowed by speed profiles [m/s^2] (v <= sqrt(a/|kappa|))."""
    reference_fraction: float = 0.8
    """Fraction of the yaw-rate, wheel-speed and acceleration limits a reference's speed
    profile may use (0 < f <= 1).  The rest is the tracker's room to correct errors: a
    reference that brakes at the full acceleration limit leaves an MPC with bounded
    control increments no way to catch up after a lag (measured: 50 mm along-track error
    on the actuated plant at f = 1)."""

    def __post_init__(self) -> None:
        _require_positive_numbers(self, "limits")
        if self.reference_fraction > 1.0:
            raise ConfigError(
                "limits.reference_fraction: expected a fraction in (0, 1], "
                f"got {self.reference_fraction!r}"
            )


@dataclass(frozen=True)
class PhysicalParams:
    """Masses and contact properties used by the physics plant."""

    body_mass: float = 4.0
    """Chassis mass [kg] (without modules)."""
    module_mass: float = 0.4
    """Mass of one steering module incl. wheel and motors [kg]."""
    wheel_width: float = 0.02
    """Wheel tread width [m] (drawing and inertia only; the collider is a sphere)."""
    friction: float = 0.8
    """Wheel-floor Coulomb friction coefficient (rubber on plywood)."""
    steer_time_constant: float = 0.02
    """First-order lag of the steering servo [s]."""
    drive_time_constant: float = 0.01
    """First-order lag of the drive velocity loop [s]."""

    def __post_init__(self) -> None:
        _require_positive_numbers(self, "physical")


def _as_points(value: Any, name: str, min_count: int) -> FloatArray:
    a = number_array(value, name, (None, 2)) if not isinstance(value, np.ndarray) else (
        np.asarray(value, dtype=float))
    if a.ndim != 2 or a.shape[1] != 2:
        raise ConfigError(f"{name}: expected a list of [x, y] pairs, got shape {a.shape}")
    if a.shape[0] < min_count:
        raise ConfigError(f"{name}: expected at least {min_count} points, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name}: expected finite coordinates, got {a.tolist()}")
    return a


@dataclass(frozen=True)
class RobotParams:
    """Geometry and limits of an N-module swerve robot."""

    name: str
    """Human-readable name."""
    module_positions: FloatArray
    """Module steering-axis positions r_i in {B} [m], shape (N, 2)."""
    wheel_radius: float
    """Wheel radius [m]."""
    footprint: FloatArray
    """Convex footprint polygon in {B} [m], counter-clockwise, shape (M, 2)."""
    limits: Limits = field(default_factory=Limits)
    """Motion and actuator limits."""
    physical: PhysicalParams = field(default_factory=PhysicalParams)
    """Masses, friction and servo lags for the physics plant."""

    def __post_init__(self) -> None:
        pos = _as_points(self.module_positions, "modules", 0)
        if pos.shape[0] < 2:
            raise ConfigError(f"modules: expected at least 2 modules, got {pos.shape[0]}")
        gaps = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
        gaps[np.diag_indices(len(pos))] = np.inf
        if np.min(gaps) < 1e-6:
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            raise ConfigError(
                f"modules: modules {min(i, j)} and {max(i, j)} coincide at {pos[i].tolist()}; "
                "expected distinct positions"
            )
        wr = self.wheel_radius
        if (
            not isinstance(wr, (int, float))
            or isinstance(wr, bool)
            or not math.isfinite(wr)
            or wr <= 0
        ):
            raise ConfigError(f"wheel_radius: expected a positive number [m], got {wr!r}")
        fp = convex_polygon_ccw(_as_points(self.footprint, "footprint", 3), "footprint")
        # The modules hold the body up and the footprint is what collides: a footprint
        # beside the modules, or modules far outside it, is a mistake in the file.
        outside = distance_outside(pos, fp)
        if np.max(outside) > wr + 1e-9:
            k = int(np.argmax(outside))
            raise ConfigError(
                f"modules[{k}]: at {pos[k].tolist()} lies {outside[k]:.3g} m outside the "
                f"footprint; expected every module inside it (to within the wheel radius "
                f"{wr:g} m)"
            )
        pos.setflags(write=False)
        fp.setflags(write=False)
        object.__setattr__(self, "module_positions", pos)
        object.__setattr__(self, "footprint", fp)
        object.__setattr__(self, "wheel_radius", float(wr))

    # -- derived constants -------------------------------------------------------
    @property
    def n_modules(self) -> int:
        """Number of modules N."""
        return int(self.module_positions.shape[0])

    @cached_property
    def module_matrix(self) -> FloatArray:
        """A (2N, 3): stacked module velocities [v1x, v1y, v2x, ...] = A @ [vx, vy, omega].

        Rows 2i and 2i+1 are [1, 0, -r_iy] and [0, 1, r_ix].
        """
        n = self.n_modules
        a = np.zeros((2 * n, 3))
        a[0::2, 0] = 1.0
        a[1::2, 1] = 1.0
        a[0::2, 2] = -self.module_positions[:, 1]
        a[1::2, 2] = self.module_positions[:, 0]
        a.setflags(write=False)
        return a

    @cached_property
    def module_pinv(self) -> FloatArray:
        """P (3, 2N): the least-squares forward kinematics, twist = P @ module velocities."""
        p = np.asarray(np.linalg.pinv(self.module_matrix), dtype=float)
        p.setflags(write=False)
        return p

    @cached_property
    def circumradius(self) -> float:
        """Largest distance from the body origin to a footprint vertex [m]."""
        return float(np.max(np.linalg.norm(self.footprint, axis=1)))

    # -- built-ins ---------------------------------------------------------------
    @classmethod
    def paper(cls) -> RobotParams:
        """The paper's 3WID3WIS robot: L = 0.15 m, 35 mm wheels, 0.28 m x 0.30 m triangle."""
        return load_robot("paper")

    @classmethod
    def swerve4(cls) -> RobotParams:
        """A 4-module square swerve (modules at (+-0.2, +-0.2) m, 0.5 m square footprint)."""
        return load_robot("swerve4")

    def with_limits(self, **changes: float) -> RobotParams:
        """A copy with some limits replaced (validated)."""
        return replace(self, limits=replace(self.limits, **changes))


BUILTIN_ROBOTS = ("paper", "swerve4")


def _limits_from(section: Any, cls: type, where: str) -> Any:
    if section is None:
        return cls()
    if not isinstance(section, dict):
        raise ConfigError(f"{where}: expected a table, got {section!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(section) - known)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown field; expected one of {sorted(known)}")
    return cls(**section)


def robot_from_dict(data: Mapping[str, object], source: str = "<dict>") -> RobotParams:
    """Build and validate a robot from the TOML structure documented in README."""
    try:
        allowed = {"name", "wheel_radius", "modules", "footprint", "limits", "physical"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"{unknown[0]}: unknown field; expected one of {sorted(allowed)}")
        for key in ("wheel_radius", "modules", "footprint"):
            if key not in data:
                raise ConfigError(f"{key}: missing required field")
        mods = data["modules"]
        if not isinstance(mods, list):
            raise ConfigError(f"modules: expected an array of tables with x, y, got {mods!r}")
        pos = []
        for i, m in enumerate(mods):
            if not isinstance(m, dict):
                raise ConfigError(f"modules[{i}]: expected a table with x and y, got {m!r}")
            known_keys(m, ("x", "y"), f"modules[{i}]")
            for k in ("x", "y"):
                v = m.get(k)
                if v is None:
                    raise ConfigError(f"modules[{i}].{k}: missing required field [m]")
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    raise ConfigError(f"modules[{i}].{k}: expected a finite number [m], got {v!r}")
            pos.append([m["x"], m["y"]])
        return RobotParams(
            name=text(data.get("name", Path(source).stem), "name"),
            module_positions=np.array(pos, dtype=float).reshape(-1, 2),
            # Raw values: RobotParams.__post_init__ checks them and names the field.
            wheel_radius=cast(float, data["wheel_radius"]),
            footprint=cast(FloatArray, data["footprint"]),
            limits=_limits_from(data.get("limits"), Limits, "limits"),
            physical=_limits_from(data.get("physical"), PhysicalParams, "physical"),
        )
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None
    except TypeError as e:  # e.g. a string where a number belongs in a dataclass field
        raise ConfigError(f"{source}: {e}") from None


def load_robot(name_or_path: str | Path) -> RobotParams:
    """Load a built-in robot by name (``paper``, ``swerve4``) or a robot TOML file."""
    data, source = read_named_document(
        str(name_or_path), BUILTIN_ROBOTS, "robots", "robot", ConfigError
    )
    return robot_from_dict(data, source=source)
