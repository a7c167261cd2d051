"""Random references for stress cases: smooth paths and four heading profiles.

A path is a chain of lines, arcs and clothoids: its curvature is piecewise linear in arc
length with |κ| <= ``max_curvature`` and |dκ/ds| <= ``max_sharpness`` (so the steering
angles a tangent heading needs change at a bounded rate; a line meeting an arc directly
would ask for a steering jump).  Heading profiles:

``tangent``        body x along the direction of travel (the paper's convention);
``fixed``          one heading throughout (pure translation);
``spin``           the heading turns at a constant rate per metre while translating;
``stop-and-turn``  drive, stop, wait for the modules to re-steer, rotate in place, wait
                   again, drive on in the new direction.

The first three go through the project's own path → trajectory pipeline
(:func:`~triswerve.reference.parametrise.trajectory_from_path`), so their speed profile
respects the robot's limits.  Rotating in place is not a path (a path cannot repeat a
point), so ``stop-and-turn`` stitches two such trajectories around a yaw profile built
here within the yaw-rate, yaw-acceleration and wheel limits.  Either way the result is
time-stamped poses; :mod:`~triswerve.stress.cases` verifies them
(:mod:`~triswerve.stress.feasibility`) after the CSV round trip and draws again if not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from triswerve.errors import ConfigError
from triswerve.reference.heading import HeadingProfile
from triswerve.reference.parametrise import trajectory_from_path
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, FloatArray

HEADING_PROFILES = ("tangent", "fixed", "spin", "stop-and-turn")
"""Heading profiles of stress references (see the module docstring)."""

_POINT_SPACING = 0.01
"""Spacing of the path points handed to the path fit [m]."""


@dataclass(frozen=True)
class CaseSpace:
    """The ranges random stress cases are drawn from."""

    path_length_m: tuple[float, float] = (2.0, 6.0)
    """Range of the path length [m] (stop-and-turn: both legs together)."""
    max_curvature: float = 3.0
    """Largest |κ| of a path [1/m] (radius 0.33 m; the paper's curve reaches 4)."""
    max_sharpness: float = 8.0
    """Largest |dκ/ds| of a clothoid [1/m^2] (0 → 3 m⁻¹ in 0.375 m)."""
    speed_cap_mps: tuple[float, float] = (0.3, 1.5)
    """Range of the reference's body-speed cap [m/s] (clipped to the robot's limit)."""
    max_offset_m: float = 0.5
    """Largest start position offset from the reference start [m] (uniform in a disc)."""
    max_offset_rad: float = 0.5 * math.pi
    """Largest start heading offset [rad] (uniform in ±)."""
    spin_rate: tuple[float, float] = (0.3, 0.9)
    """Spin rate as a fraction of f · max_yaw_rate at the speed cap [-]."""
    fault_probability: float = 0.5
    """With faults on: chance that a case on a faultable plant gets one fault [-]."""
    headings: tuple[str, ...] = HEADING_PROFILES
    """Heading profiles to cycle through."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            where = f"stress.{f.name}"
            if f.name == "headings":
                bad = [h for h in v if h not in HEADING_PROFILES]
                if not v or bad:
                    raise ConfigError(f"{where}: expected a non-empty subset of "
                                      f"{list(HEADING_PROFILES)}, got {list(v)!r}")
                continue
            vals = v if isinstance(v, tuple) else (v,)
            if not all(isinstance(x, (int, float)) and math.isfinite(x) and x >= 0
                       for x in vals):
                raise ConfigError(f"{where}: expected finite numbers >= 0, got {v!r}")
            if isinstance(v, tuple) and not (len(v) == 2 and 0 < v[0] <= v[1]):
                raise ConfigError(f"{where}: expected (low, high) with 0 < low <= high, "
                                  f"got {v!r}")
        if not 0.0 <= self.fault_probability <= 1.0:
            raise ConfigError(f"stress.fault_probability: expected a number in [0, 1], "
                              f"got {self.fault_probability!r}")
        if self.max_curvature <= 0 or self.max_sharpness <= 0:
            raise ConfigError("stress.max_curvature, max_sharpness: expected positive numbers")


def random_path(rng: np.random.Generator, length: float, space: CaseSpace, *,
                start: tuple[float, float] = (0.0, 0.0), direction: float = 0.0
                ) -> FloatArray:
    """Points every centimetre along a random line / arc / clothoid chain, shape (M, 2).

    Pieces alternate between constant curvature (a line with probability 0.3, else an
    arc of |κ| in [0.3, 1] · max_curvature, 0.2–1.5 m long) and a clothoid ramping to
    the next piece's curvature at a random sharpness up to ``max_sharpness``.
    """
    kmax, smax = space.max_curvature, space.max_sharpness
    s_knots, k_knots = [0.0], [0.0]
    while s_knots[-1] < length:
        target = 0.0 if rng.random() < 0.3 else float(rng.choice([-1.0, 1.0])
                                                      * rng.uniform(0.3, 1.0) * kmax)
        sharp = rng.uniform(0.3, 1.0) * smax
        ramp = abs(target - k_knots[-1]) / sharp
        hold = rng.uniform(0.2, 1.5)
        s_knots += [s_knots[-1] + ramp, s_knots[-1] + ramp + hold]
        k_knots += [target, target]
    n = max(math.ceil(length / (_POINT_SPACING / 4)), 8)
    s = np.linspace(0.0, length, n + 1)
    kappa = np.interp(s, s_knots, k_knots)
    ds = np.diff(s)
    phi = direction + np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)])
    mid = 0.5 * (phi[1:] + phi[:-1])
    xy = np.zeros((n + 1, 2))
    xy[1:, 0] = np.cumsum(np.cos(mid) * ds)
    xy[1:, 1] = np.cumsum(np.sin(mid) * ds)
    xy += np.asarray(start, dtype=float)
    return xy[::4] if n % 4 == 0 else np.vstack([xy[::4], xy[-1:]])


def generation_limits(params: RobotParams) -> RobotParams:
    """The robot with its acceleration budget split between along-track and lateral.

    The speed profile bounds longitudinal acceleration (at f · max_body_accel) and
    lateral acceleration (at max_lateral_accel, in full) separately, so together they
    may exceed max_body_accel in {W} (2.56 m/s² for the paper robot's 1.6 and 2.0
    against 2.0).  Profiles are built with 0.6 of the limit along the track and
    0.8 · f of it across, whose norm is f · max_body_accel.
    """
    lim = params.limits
    a = lim.max_body_accel
    return params.with_limits(max_body_accel=0.6 * a,
                              max_lateral_accel=min(lim.max_lateral_accel,
                                                    0.8 * lim.reference_fraction * a))


def random_reference(rng: np.random.Generator, params: RobotParams, space: CaseSpace,
                     heading: str, speed_cap: float, dt: float = DEFAULT_DT
                     ) -> tuple[FloatArray, FloatArray]:
    """Time-stamped poses of a random reference with the given heading profile.

    Returns
    -------
    t : array (K,)
        Times k · dt [s].
    poses : array (K, 3)
        Poses [x, y, θ] in {W} [m, m, rad], θ continuous.
    """
    gen = generation_limits(params)
    length = float(rng.uniform(*space.path_length_m))
    direction = float(rng.uniform(-math.pi, math.pi))
    if heading == "stop-and-turn":
        poses = _stop_and_turn(rng, gen, space, length, direction, speed_cap, dt)
    else:
        xy = random_path(rng, length, space, direction=direction)
        traj = trajectory_from_path(gen, xy, heading=_heading(rng, params, space, heading,
                                                              xy, speed_cap),
                                    speed=speed_cap, dt=dt, name=heading)
        poses = np.array(traj.states)
    return np.arange(len(poses), dtype=np.float64) * dt, poses


def _heading(rng: np.random.Generator, params: RobotParams, space: CaseSpace, heading: str,
             xy: FloatArray, speed_cap: float) -> HeadingProfile | float | FloatArray:
    if heading == "tangent":
        return HeadingProfile.tangent()
    if heading == "fixed":
        return float(rng.uniform(-math.pi, math.pi))
    if heading == "spin":
        lim = params.limits
        rate = rng.uniform(*space.spin_rate) * lim.reference_fraction * lim.max_yaw_rate
        # Per metre of path; below 0.5 / r_max so no module's velocity comes near zero
        # (where its steering would have to whirl round).
        r_max = float(np.max(np.hypot(*params.module_positions.T)))
        per_m = min(rate / speed_cap, 0.5 / r_max) * float(rng.choice([-1.0, 1.0]))
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        return float(rng.uniform(-math.pi, math.pi)) + per_m * s
    raise ConfigError(f"heading profile: expected one of {list(HEADING_PROFILES)}, "
                      f"got {heading!r}")


def _leg(gen: RobotParams, xy: FloatArray, speed_cap: float, dt: float) -> Trajectory:
    return trajectory_from_path(gen, xy, heading="tangent", speed=speed_cap, dt=dt,
                                name="stop-and-turn")


def _stop_and_turn(rng: np.random.Generator, gen: RobotParams, space: CaseSpace,
                   length: float, direction: float, speed_cap: float, dt: float
                   ) -> FloatArray:
    """Leg A (tangent heading, ends at rest), a dwell, a rotation in place by 45–180°,
    a dwell, leg B (tangent heading, starts at rest in the new direction)."""
    split = float(rng.uniform(0.3, 0.7))
    a = _leg(gen, random_path(rng, split * length, space, direction=direction), speed_cap, dt)
    end = a.states[-1]
    turn = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.25 * math.pi, math.pi))
    b_path = random_path(rng, (1.0 - split) * length, space, start=(end[0], end[1]),
                         direction=float(end[2]) + turn)
    b = np.array(_leg(gen, b_path, speed_cap, dt).states)
    # Leg B's heading, unwrapped next to where the rotation is meant to end.
    b[:, 2] += 2.0 * math.pi * round((end[2] + turn - b[0, 2]) / (2.0 * math.pi))
    yaw = rotation_in_place(float(end[2]), float(b[0, 2]), gen, dt)
    dwell = dwell_steps(gen, dt)
    spin = np.column_stack([np.full((len(yaw), 2), end[:2]), yaw])
    hold_a = np.repeat(end[None], dwell, axis=0)
    hold_b = np.repeat(spin[-1:], dwell, axis=0)
    return np.vstack([a.states, hold_a, spin[1:], hold_b, b[1:]])


def dwell_steps(params: RobotParams, dt: float) -> int:
    """Steps at rest long enough for any module to re-steer by π/2 (the most it ever
    needs, with δ / δ + π) at 90 % of f · max_steer_rate, plus one."""
    lim = params.limits
    rate = 0.9 * lim.reference_fraction * lim.max_steer_rate
    return math.ceil(0.5 * math.pi / rate / dt) + 1


def rotation_in_place(theta0: float, theta1: float, params: RobotParams, dt: float
                      ) -> FloatArray:
    """Headings every ``dt`` of a trapezoidal yaw-rate profile from ``theta0`` to
    ``theta1`` at rest [rad], first and last sample included.

    Peak rate and acceleration are 90 % of f times the yaw limits, lowered so the
    outermost module's wheel stays within f times its speed and acceleration limits.
    """
    lim = params.limits
    f = 0.9 * lim.reference_fraction
    r_max = float(np.max(np.hypot(*params.module_positions.T)))
    w = f * min(lim.max_yaw_rate, lim.max_wheel_speed / r_max)
    alpha = f * min(lim.max_yaw_accel, lim.max_wheel_accel / r_max)
    total = abs(theta1 - theta0)
    if total == 0.0:
        return np.array([theta0])
    t_acc = w / alpha
    if alpha * t_acc**2 > total:  # triangle: never reaches the peak rate
        t_acc = math.sqrt(total / alpha)
        w = alpha * t_acc
    t_flat = (total - alpha * t_acc**2) / w
    duration = 2.0 * t_acc + t_flat
    t = np.arange(math.ceil(duration / dt) + 1) * dt
    t = np.minimum(t, duration)
    up = 0.5 * alpha * np.minimum(t, t_acc) ** 2
    flat = w * np.clip(t - t_acc, 0.0, t_flat)
    down_t = np.clip(t - t_acc - t_flat, 0.0, t_acc)
    down = w * down_t - 0.5 * alpha * down_t**2
    angle = np.minimum(up + flat + down, total)
    return theta0 + math.copysign(1.0, theta1 - theta0) * angle
