"""Built-in and path trajectories: exact SE(2) consistency, headings, the paper's line."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ref_random_paths import smooth_paths

from triswerve.errors import TrajectoryError
from triswerve.geometry import se2_exp_step
from triswerve.reference import (
    BUILTIN_TRAJECTORIES,
    HeadingProfile,
    arc_length,
    builtin_trajectory,
    fit_path,
    limit_usage,
    load_trajectory,
    trajectory_from_path,
)
from triswerve.robot.params import RobotParams

PAPER = RobotParams.paper()


def _replay(traj):
    """Integrate the controls step by step from the first state (no re-anchoring)."""
    x = traj.states[0].copy()
    out = [x]
    for k in range(len(traj) - 1):
        x = se2_exp_step(x, traj.controls[k], traj.dt)
        out.append(x)
    return np.array(out)


@pytest.fixture(scope="module", params=["straight", "circle", "figure-eight"])
def builtin(request):
    return builtin_trajectory(request.param, PAPER)


def test_builtin_controls_reproduce_states(builtin):
    np.testing.assert_allclose(_replay(builtin), builtin.states, atol=1e-9, rtol=0)


def test_builtins_start_and_end_at_rest(builtin):
    assert np.all(builtin.controls[-1] == 0.0)
    assert builtin.speed[0] <= PAPER.limits.max_body_accel * builtin.dt
    assert builtin.t[0] == 0.0
    np.testing.assert_allclose(np.diff(builtin.t), builtin.dt, rtol=1e-12)


def test_tangent_heading_means_no_side_slip_and_omega_is_v_kappa(builtin):
    """Tangent-aligned: vy ~ 0 and omega = v kappa.

    The constant twist between two poses on a curve whose curvature changes has a small
    vy ~ kappa' v^3 dt^2 / 12 (figure-eight: ~1e-4 m/s); omega is the step's mean, so it
    is compared with v times the step's mean curvature (error O(dt^2))."""
    u = builtin.controls[:-1]
    assert np.max(np.abs(u[:, 1])) < 2e-4
    kmid = 0.5 * (builtin.kappa[:-1] + builtin.kappa[1:])
    np.testing.assert_allclose(u[:, 2], u[:, 0] * kmid, atol=1e-3)


@settings(max_examples=40, deadline=None)
@given(path=smooth_paths(), dt=st.sampled_from([0.01, 0.02, 0.005]))
def test_random_path_controls_reproduce_states(path, dt):
    xy, heading = path
    traj = trajectory_from_path(PAPER, xy, heading=heading, dt=dt)
    np.testing.assert_allclose(_replay(traj), traj.states, atol=1e-9, rtol=0)
    # Starts and ends on the path's end points; headings continuous.
    np.testing.assert_allclose(traj.states[0, :2], xy[0], atol=1e-9)
    np.testing.assert_allclose(traj.states[-1, :2], xy[-1], atol=1e-9)
    assert np.max(np.abs(np.diff(traj.states[:, 2]))) <= PAPER.limits.max_yaw_rate * dt * 1.001
    assert np.all(np.diff(traj.s) >= 0) and traj.s[0] == 0.0


def test_straight_is_the_papers_line():
    traj = builtin_trajectory("straight", PAPER)
    assert traj.s[-1] == pytest.approx(8.0, abs=1e-9)
    np.testing.assert_allclose(traj.states[-1], [8.0, 0.0, 0.0], atol=1e-9)
    # Peak 1.5 m/s: 10 ms mean speeds and the whole-period rounding lower it < 0.2 %.
    assert np.max(traj.speed) == pytest.approx(1.5, rel=2e-3)
    assert np.max(traj.speed) <= 1.5
    assert np.all(traj.states[:, 1:] == 0.0)
    # Trapezoid at the reference's share of the acceleration limit (0.8 x 2 m/s^2):
    # L / v + v / a = 6.271 s, plus rounding to whole 10 ms periods.
    accel = PAPER.limits.reference_fraction * PAPER.limits.max_body_accel
    assert traj.duration == pytest.approx(8.0 / 1.5 + 1.5 / accel, abs=0.011)


def test_circle_and_figure_eight_geometry():
    c = builtin_trajectory("circle", PAPER)
    assert c.s[-1] == pytest.approx(2 * np.pi, rel=1e-9)
    np.testing.assert_allclose(c.states[-1], [0.0, 0.0, 2 * np.pi], atol=1e-9)
    np.testing.assert_allclose(c.kappa, 1.0, rtol=3e-5)  # 1.4e-5 at the spline's ends
    f = builtin_trajectory("figure-eight", PAPER)
    assert np.max(np.abs(f.kappa)) == pytest.approx(3.0, rel=1e-3)
    np.testing.assert_allclose(f.states[-1, :2], [0.0, 0.0], atol=1e-9)
    # One loop of a figure-eight turns one way, then back: net heading change 0.
    assert f.states[-1, 2] - f.states[0, 2] == pytest.approx(0.0, abs=1e-6)


def test_speed_option_caps_builtins():
    for name in ("straight", "circle", "figure-eight"):
        traj = load_trajectory(name, PAPER, speed=0.5)
        assert np.max(traj.speed) <= 0.5 * (1 + 1e-9)
        assert np.max(traj.speed) > 0.49


def test_fixed_heading_translates_only():
    a = np.linspace(0, 2 * np.pi, 400)
    traj = trajectory_from_path(PAPER, np.column_stack([np.sin(a), 1 - np.cos(a)]),
                                heading=0.7)
    np.testing.assert_allclose(traj.states[:, 2], 0.7, atol=1e-12)
    np.testing.assert_allclose(traj.controls[:, 2], 0.0, atol=1e-9)


def test_tangent_offset_heading():
    a = np.linspace(0, np.pi, 300)
    xy = np.column_stack([np.sin(a), 1 - np.cos(a)])
    traj = trajectory_from_path(PAPER, xy, heading=HeadingProfile.tangent(np.pi / 2))
    # Body x points 90 degrees left of the travel direction, so the robot moves along
    # its -y axis: vx ~ 0, vy < 0.
    u = traj.controls[:-1]
    assert np.max(np.abs(u[:, 0])) < 1e-6
    assert np.all(u[1:, 1] < 0)


def test_given_headings_are_kept_at_the_points():
    """A planner's headings: interpolated (PCHIP, no overshoot) and passed exactly at the
    given points, wrapped input unwrapped."""
    t = np.linspace(0, 3, 301)
    xy = np.column_stack([t, 0.5 * np.sin(t)])
    th = 1.0 + 2.5 * np.sin(2 * t)
    wrapped = np.angle(np.exp(1j * th))
    g = fit_path(xy, wrapped)
    # The spline parameter is chord length: evaluate at the points' own parameter.
    assert g.given_heading is not None
    np.testing.assert_allclose(g.given_heading(arc_length(xy)), th, atol=1e-12)
    traj = trajectory_from_path(PAPER, xy, heading=wrapped)
    assert traj.states[0, 2] == pytest.approx(th[0], abs=1e-12)
    assert traj.states[-1, 2] == pytest.approx(th[-1], abs=1e-12)
    # No overshoot beyond the given range.
    assert np.min(traj.states[:, 2]) >= th.min() - 1e-9
    assert np.max(traj.states[:, 2]) <= th.max() + 1e-9


def test_cusp_stops_with_fixed_heading_and_is_rejected_with_tangent_heading():
    """Out along +x and straight back: the robot must stop at the turning point."""
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1e-4]])
    traj = trajectory_from_path(PAPER, xy, heading=0.0)
    i = int(np.argmax(traj.states[:, 0]))
    assert traj.states[i, 0] == pytest.approx(1.0, abs=1e-3)
    assert traj.speed[i - 1] < 0.05 and traj.speed[i] < 0.05
    assert limit_usage(PAPER, traj)["body_accel"] <= 1 + 1e-3
    with pytest.raises(TrajectoryError, match="cusp"):
        trajectory_from_path(PAPER, xy)


def test_unknown_name_lists_builtins():
    with pytest.raises(TrajectoryError) as e:
        load_trajectory("zigzag", PAPER)
    msg = str(e.value)
    assert "zigzag" in msg
    for name in BUILTIN_TRAJECTORIES:
        assert name in msg


def _planner_available():
    try:
        import triswerve.planning.builtin  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(_planner_available(),
                    reason="planner present: test_complex_from_planner covers 'complex'")
def test_complex_is_recognised_and_needs_the_planner():
    with pytest.raises(TrajectoryError, match="needs the planner"):
        load_trajectory("complex", PAPER)


@pytest.mark.skipif(not _planner_available(),
                    reason="triswerve.planning.builtin is not available yet")
def test_complex_from_planner():
    from triswerve.planning.builtin import complex_path_poses

    poses = np.asarray(complex_path_poses(PAPER))
    traj = load_trajectory("complex", PAPER)
    np.testing.assert_allclose(traj.states[0], poses[0], atol=1e-9)
    np.testing.assert_allclose(traj.states[-1, :2], poses[-1, :2], atol=1e-9)
    np.testing.assert_allclose(_replay(traj), traj.states, atol=1e-9, rtol=0)
    use = limit_usage(PAPER, traj)
    assert use["yaw_rate"] <= 1 + 1e-3 and use["wheel_speed"] <= 1 + 1e-3
    assert use["lateral_accel"] <= 1.01 and use["body_speed"] <= 1 + 1e-9
    # The planner's headings are kept: at each planner point's arc length (nearest
    # reference sample within 1 cm), the heading agrees to the interpolation error.
    from scipy.spatial import cKDTree

    d, i = cKDTree(traj.states[:, :2]).query(poses[:, :2])
    assert np.max(d) < 0.01
    gap = np.abs(traj.states[i, 2] - np.unwrap(poses[:, 2]))
    assert np.max(gap) < 0.05
