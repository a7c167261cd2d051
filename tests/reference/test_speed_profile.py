"""The speed profile keeps every limit on random smooth paths and heading modes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ref_random_paths import smooth_paths

from triswerve.reference import (
    fit_path,
    limit_usage,
    speed_profile,
    trajectory_from_path,
)
from triswerve.reference.heading import resolve_heading
from triswerve.reference.speed_profile import module_directions
from triswerve.robot.params import RobotParams

PAPER = RobotParams.paper()
SWERVE4 = RobotParams.swerve4()


@settings(max_examples=60, deadline=None)
@given(path=smooth_paths(), robot=st.sampled_from([PAPER, SWERVE4]),
       speed=st.sampled_from([None, 0.4, 0.9, 5.0]))
def test_trajectory_respects_limits(path, robot, speed):
    """Measured on the final 10 ms controls (limit_usage).  Tolerances: speed-type limits
    are caps per sample (1e-3 covers sampling between grid nodes); lateral acceleration
    pairs a step's mean speed with the curvature at its start (1 %); longitudinal
    acceleration is exact (1e-3).  Yaw and wheel accelerations are imposed
    approximately (explicit scheme on a 5 mm grid): within 15 %, measured worst 11 %."""
    xy, heading = path
    traj = trajectory_from_path(robot, xy, heading=heading, speed=speed)
    use = limit_usage(robot, traj)
    # Caps hold at the grid nodes; the 10 ms resampling between them may pass one by
    # round-off (measured 1.1e-5 relative on a path whose heading jumps).
    assert use["body_speed"] <= 1.0 + 1e-4
    if speed is not None:
        assert np.max(traj.speed) <= speed * (1.0 + 1e-4)
    assert use["yaw_rate"] <= 1.0 + 1e-3
    assert use["wheel_speed"] <= 1.0 + 1e-3
    assert use["lateral_accel"] <= 1.01
    assert use["body_accel"] <= 1.0 + 1e-3
    assert use["yaw_accel"] <= 1.15
    assert use["wheel_accel"] <= 1.15
    # Starts and ends at rest.
    assert np.all(traj.controls[-1] == 0.0)
    assert traj.speed[0] <= robot.limits.max_body_accel * traj.dt


@settings(max_examples=60, deadline=None)
@given(path=smooth_paths(), robot=st.sampled_from([PAPER, SWERVE4]))
def test_profile_grid_respects_caps_and_acceleration(path, robot):
    """On the profile's own grid: every speed cap exactly, |dv/dt| <= f max_body_accel
    (f = reference_fraction for rate and acceleration limits)."""
    xy, heading = path
    prof_h, per_point = resolve_heading(heading, len(xy))
    g = fit_path(xy, per_point)
    s = np.linspace(0.0, g.length, max(int(np.ceil(g.length / 0.005)), 2) + 1)
    th, phi, kap = prof_h.at(g, s), g.tangent_angle(s), g.curvature(s)
    prof = speed_profile(robot, s, phi, th, kap)
    v, lim = prof.v, robot.limits
    f = lim.reference_fraction
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.all(v <= lim.max_body_speed * (1 + 1e-12))
    assert np.all(v**2 * np.abs(kap) <= lim.max_lateral_accel * (1 + 1e-9))
    dth = np.gradient(th, s)
    assert np.all(v * np.abs(dth) <= f * lim.max_yaw_rate * (1 + 1e-9))
    c = module_directions(robot, phi, th, dth)
    assert np.all(v[:, None] * np.hypot(c[..., 0], c[..., 1])
                  <= f * lim.max_wheel_speed * (1 + 1e-9))
    a = np.diff(v**2) / (2 * np.diff(s))
    assert np.all(np.abs(a) <= f * lim.max_body_accel * (1 + 1e-9))


def test_lateral_limit_sets_circle_speed():
    """r = 1 m: v = sqrt(a_lat r) = sqrt(2) m/s (yaw 1.41 < 4 rad/s) on a robot whose body
    acceleration allows it; on the paper robot the body's inertial acceleration (here all
    centripetal) keeps f of max_body_accel: v = sqrt(0.8 * 2 * 1); and by default the
    reference also keeps f of the body speed (1.2 m/s)."""
    a = np.linspace(0, 2 * np.pi, 1001)
    path = np.column_stack([np.sin(a), 1 - np.cos(a)])
    strong = PAPER.with_limits(max_body_accel=10.0)
    assert np.max(trajectory_from_path(strong, path, speed=1.5).speed) == pytest.approx(
        np.sqrt(2.0), rel=3e-3)
    lim = PAPER.limits
    v = np.max(trajectory_from_path(PAPER, path, speed=1.5).speed)
    assert v == pytest.approx(np.sqrt(lim.reference_fraction * lim.max_body_accel), rel=2e-3)
    default = trajectory_from_path(PAPER, path)
    assert np.max(default.speed) == pytest.approx(lim.reference_fraction * lim.max_body_speed,
                                                  rel=3e-3)


def test_steering_rate_cap_keeps_the_modules_within_their_steering_rate():
    """A wavy path whose heading turns 4 rad per metre makes the modules steer fast: the
    profile keeps every module's steering rate (modulo pi) within f * the limit.  Not
    vacuous: without the cap (a robot with an unlimited steering rate) the same path
    asks for 12.6 rad/s, above the 10 rad/s limit."""
    import dataclasses

    from triswerve.robot.kinematics import inverse_kinematics_many

    s = np.linspace(0.0, 2.0, 801)
    path = np.column_stack([s, 0.3 * np.sin(3.0 * s)])
    heading = 4.0 * s
    lim = PAPER.limits

    def steering_rate(traj) -> float:
        speeds, ang = inverse_kinematics_many(PAPER, traj.controls)
        d = np.diff(np.unwrap(ang, period=np.pi, axis=0), axis=0) / traj.dt
        moving = (speeds[1:] > 1e-3) & (speeds[:-1] > 1e-3)
        return float(np.max(np.abs(d[moving])))

    free = dataclasses.replace(PAPER, limits=dataclasses.replace(lim, max_steer_rate=1e6))
    assert steering_rate(trajectory_from_path(free, path, heading=heading)) > \
        lim.max_steer_rate
    rate = steering_rate(trajectory_from_path(PAPER, path, heading=heading))
    # The cap holds at the grid nodes, between samples to first order (1 % here).
    assert rate <= 1.01 * lim.reference_fraction * lim.max_steer_rate


def test_yaw_rate_limit_binds_when_spinning_while_driving():
    """Heading turning 2 rad per metre: at 0.8 x 4 rad/s the speed is capped at 1.6 m/s
    -> at the body cap f x 1.5 = 1.2 m/s; at 8 rad/m, 0.4 m/s (wheel speeds permitting)."""
    x = np.linspace(0.0, 4.0, 41)
    xy = np.column_stack([x, np.zeros_like(x)])
    f = PAPER.limits.reference_fraction
    for rate, expect in ((2.0, 1.2), (8.0, 0.4)):
        # Headings per point change by < pi (consecutive headings are unwrapped).
        traj = trajectory_from_path(PAPER, xy, heading=rate * x)
        v = traj.speed
        use = limit_usage(PAPER, traj)
        assert np.max(v) <= expect * (1 + 1e-3)
        assert use["yaw_rate"] <= f + 1e-3 and use["wheel_speed"] <= f + 1e-3


def test_wheel_speed_limit_binds():
    """Fixed heading, spinning fast: limited by wheel speed (its reference share), not
    body speed."""
    robot = PAPER.with_limits(max_wheel_speed=1.0, max_yaw_rate=20.0)
    x = np.linspace(0.0, 4.0, 81)
    xy = np.column_stack([x, np.zeros_like(x)])
    traj = trajectory_from_path(robot, xy, heading=5.0 * x)
    use = limit_usage(robot, traj)
    assert use["wheel_speed"] == pytest.approx(robot.limits.reference_fraction, abs=1e-2)
    assert use["body_speed"] < 0.7
