"""Module command logic: flips, hold at rest, steering-rate limit, desaturation."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from triswerve import BodyTwist, RobotParams
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.modules import (
    ModuleCommandConfig,
    ModuleCommander,
    desaturate_speeds,
    desaturate_twists,
    optimize_modules,
    rate_limit_angles,
)

angle = st.floats(-20.0, 20.0, allow_nan=False)
speed = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(speed, angle, angle), min_size=1, max_size=6))
def test_optimisation_turns_at_most_90_deg_and_keeps_ground_velocity(rows: list) -> None:
    v, target, current = (np.array(c) for c in zip(*rows, strict=True))
    v2, a2 = optimize_modules(v, target, current)
    assert np.all(np.abs(a2 - current) <= np.pi / 2 + 1e-12)
    np.testing.assert_allclose(v2 * np.cos(a2), v * np.cos(target), atol=1e-9)
    np.testing.assert_allclose(v2 * np.sin(a2), v * np.sin(target), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.tuples(speed, speed, st.floats(-20, 20)))
def test_desaturation_respects_limit_and_keeps_direction(u: tuple[float, float, float]) -> None:
    p = RobotParams.paper()
    scaled = desaturate_twists(p, np.array(u))
    speeds, _ = inverse_kinematics_many(p, scaled)
    assert np.max(speeds) <= p.limits.max_wheel_speed * (1 + 1e-12)
    # Same direction: scaled = c * u with 0 < c <= 1.
    norm = np.linalg.norm(u)
    if norm > 1e-9:
        c = float(np.dot(scaled, u) / norm**2)
        assert 0.0 < c <= 1.0 + 1e-12
        np.testing.assert_allclose(scaled, c * np.array(u), atol=1e-12)


def test_desaturate_speeds_factor() -> None:
    v, f = desaturate_speeds([1.0, -4.0, 2.0], 2.0)
    np.testing.assert_allclose(v, [0.5, -2.0, 1.0])
    assert f == 0.5
    v, f = desaturate_speeds([1.0, -1.5], 2.0)
    assert f == 1.0


def test_module_holds_angle_at_rest() -> None:
    p = RobotParams.paper()
    m = ModuleCommander(p, ModuleCommandConfig(rate_limit=False))
    m.command(BodyTwist(0.0, 1.0, 0.0))
    before = m.angles
    cmd = m.command(BodyTwist(0.0, 0.0, 0.0))
    np.testing.assert_allclose(cmd.modules.angles, before)
    np.testing.assert_allclose(cmd.modules.speeds, 0.0)


def test_steering_rate_limit_and_convergence() -> None:
    p = RobotParams.paper()
    dt = 0.01
    m = ModuleCommander(p, dt=dt)
    step = p.limits.max_steer_rate * dt
    prev = m.angles
    for _ in range(30):
        cmd = m.command(BodyTwist(0.0, 1.0, 0.0))
        assert np.all(np.abs(cmd.modules.angles - prev) <= step + 1e-12)
        prev = cmd.modules.angles
    np.testing.assert_allclose(prev, np.pi / 2, atol=1e-12)


def test_reversal_flips_speed_instead_of_turning() -> None:
    p = RobotParams.paper()
    m = ModuleCommander(p, ModuleCommandConfig(rate_limit=False))
    m.command(BodyTwist(1.0, 0.0, 0.0))
    cmd = m.command(BodyTwist(-1.0, 0.0, 0.0))
    np.testing.assert_allclose(cmd.modules.angles, 0.0, atol=1e-12)
    np.testing.assert_allclose(cmd.modules.speeds, -1.0)


def test_cosine_scaling_slows_misaligned_wheels() -> None:
    p = RobotParams.paper()
    m = ModuleCommander(p, ModuleCommandConfig(cosine_scaling=True))
    cmd = m.command(BodyTwist(0.0, 1.0, 0.0))  # wheels at 0 rad asked to point at 90 deg
    np.testing.assert_allclose(cmd.modules.speeds, 0.0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.tuples(speed, speed, st.floats(-20, 20)), st.lists(angle, min_size=3, max_size=3))
def test_commander_desaturates_and_realises_the_twist(u: tuple, start: list) -> None:
    """Without the rate limit, the setpoints realise exactly the desaturated twist."""
    p = RobotParams.paper()
    m = ModuleCommander(p, ModuleCommandConfig(rate_limit=False, rest_speed=0.0))
    m.reset(start)
    cmd = m.command(np.array(u))
    np.testing.assert_allclose(cmd.twist.as_array(), desaturate_twists(p, np.array(u)), atol=1e-12)
    assert np.max(np.abs(cmd.modules.speeds)) <= p.limits.max_wheel_speed * (1 + 1e-12)
    assert np.all(np.abs(cmd.modules.angles - np.array(start)) <= np.pi / 2 + 1e-9)
    w = p.module_matrix @ cmd.twist.as_array()
    np.testing.assert_allclose(cmd.modules.speeds * np.cos(cmd.modules.angles), w[0::2], atol=1e-9)
    np.testing.assert_allclose(cmd.modules.speeds * np.sin(cmd.modules.angles), w[1::2], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.tuples(speed, speed, st.floats(-20, 20)), st.lists(angle, min_size=3, max_size=3),
       st.booleans(), st.booleans())
def test_commander_equals_the_vectorised_module_functions(u: tuple, start: list, cosine: bool,
                                                           limit: bool) -> None:
    """The commander's per-module float code is the composition of the public numpy
    functions: desaturate, optimize_modules, hold at rest, cosine scaling, rate limits
    (steering rate, and wheel acceleration from the wheels' last set points)."""
    p = RobotParams.paper()
    cfg = ModuleCommandConfig(cosine_scaling=cosine, rate_limit=limit)
    m = ModuleCommander(p, cfg)
    m.reset(start)
    cmd = m.command(np.array(u))
    prev_speeds = np.zeros(3)  # reset() starts the wheels at rest
    tw = desaturate_twists(p, np.array(u))
    w = p.module_matrix @ tw
    cur = np.array(start)
    raw = np.arctan2(w[1::2], w[0::2])
    d = np.remainder(raw - cur + np.pi, 2 * np.pi) - np.pi
    # Round-off may tip a module lying exactly on a decision boundary either way.
    assume(np.all(np.abs(np.abs(d) - np.pi / 2) > 1e-9))
    assume(np.all(np.abs(np.hypot(w[0::2], w[1::2]) - cfg.rest_speed) > 1e-12))
    v, a = optimize_modules(np.hypot(w[0::2], w[1::2]), raw, cur)
    a = np.where(np.abs(v) < cfg.rest_speed, cur, a)
    if cosine:
        v = v * np.cos(a - cur)
    if limit:
        a = rate_limit_angles(a, cur, p.limits.max_steer_rate, m.dt)
        dv = p.limits.max_wheel_accel * m.dt
        v = np.clip(v, prev_speeds - dv, prev_speeds + dv)  # the wheel-acceleration limit
    np.testing.assert_allclose(cmd.twist.as_array(), tw, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cmd.modules.speeds, v, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(cmd.modules.angles, a, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(m.last_scale * np.linalg.norm(u), np.linalg.norm(tw),
                               rtol=1e-12, atol=1e-12)
