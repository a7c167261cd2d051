"""Every reference built from a path keeps the headroom the profile promises, measured
on its 10 ms samples: rates and accelerations within ``reference_fraction`` of each
limit, lateral acceleration within the limit, body speed within its cap (1 %
tolerance, :data:`~triswerve.reference.parametrise.HEADROOM_TOLERANCE`), on random
paths with sharp corners, per-point headings and stops to turn in place."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.errors import TrajectoryError
from triswerve.reference.checks import HEADROOM_KEYS, limit_usage
from triswerve.reference.parametrise import HEADROOM_TOLERANCE, trajectory_from_path
from triswerve.robot.params import RobotParams

ROBOTS = [RobotParams.paper(), RobotParams.swerve4()]


@st.composite
def corner_paths(draw):
    """(xy, heading): 2-6 waypoints 5 cm-2 m apart turning up to 3 rad at each, with a
    tangent, fixed or per-point heading; per-point headings may stop at a waypoint and
    turn in place (the waypoint repeated with another heading)."""
    n = draw(st.integers(2, 6))
    lengths = np.array(draw(st.lists(st.floats(0.05, 2.0), min_size=n - 1, max_size=n - 1)))
    turns = np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=n - 1, max_size=n - 1)))
    ang = np.cumsum(turns) + draw(st.floats(-3.0, 3.0))
    xy = np.vstack([[0.0, 0.0], np.cumsum(np.column_stack([lengths * np.cos(ang),
                                                            lengths * np.sin(ang)]), axis=0)])
    mode = draw(st.sampled_from(["tangent", "fixed", "given", "stop-and-turn"]))
    if mode == "tangent":
        return xy, "tangent"
    if mode == "fixed":
        return xy, draw(st.floats(-3.0, 3.0))
    heading = np.cumsum(draw(st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)))
    if mode == "stop-and-turn":
        i = draw(st.integers(1, n - 1))
        xy = np.insert(xy, i, xy[i], axis=0)
        heading = np.insert(heading, i, heading[i] + draw(st.floats(-2.0, 2.0)))
    return xy, heading


@settings(max_examples=40, deadline=None)
@given(path=corner_paths(), robot=st.sampled_from(ROBOTS),
       speed=st.one_of(st.none(), st.floats(0.1, 1.5)))
def test_reference_keeps_the_promised_headroom(path, robot, speed):
    xy, heading = path
    try:
        traj = trajectory_from_path(robot, xy, heading=heading, speed=speed)
    except TrajectoryError as e:
        # Only the documented refusal: a tangent heading cannot follow a cusp.
        assert "cusp" in str(e)
        return
    use = limit_usage(robot, traj)
    f = robot.limits.reference_fraction
    tol = 1.0 + HEADROOM_TOLERANCE
    for key in HEADROOM_KEYS:
        assert use[key] <= f * tol, (key, use[key] / f)
    assert use["lateral_accel"] <= tol
    lim = robot.limits
    cap = f * lim.max_body_speed if speed is None else min(speed, lim.max_body_speed)
    assert float(np.max(traj.speed)) <= cap * (1 + 1e-4)
