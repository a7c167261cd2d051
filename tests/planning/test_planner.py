"""plan(): the paper map's path, endpoint errors, and the built-in complex path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_dense_collision_free, dense_min_clearance, door_map
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.errors import (
    GoalOccupied,
    NoValidPathCouldBeFound,
    OutsideMap,
    PlanningError,
    StartOccupied,
)
from triswerve.planning.builtin import complex_path_poses
from triswerve.planning.collision import footprint_width
from triswerve.planning.maps import load_map
from triswerve.planning.planner import PlannedPath, plan
from triswerve.robot.params import load_robot

ROBOT = load_robot("paper")
PAPER = load_map("paper")


@pytest.fixture(scope="module", params=["se2", "triangulation"])
def paper_path(request) -> PlannedPath:
    return plan(PAPER, ROBOT, (0.0, 0.0, 0.0), (0.0, 3.0, 0.0), planner=request.param)


def test_paper_path_is_collision_free_and_curvature_about_4(paper_path):
    p = paper_path
    assert p.planner in ("se2", "triangulation")
    c = assert_dense_collision_free(PAPER, ROBOT.footprint, p.poses)
    # The reported clearance is the minimum over the continuous path, not only the poses.
    assert p.min_clearance_m <= c
    assert p.min_clearance_m == pytest.approx(
        dense_min_clearance(PAPER, ROBOT.footprint, p.poses), abs=1e-9)
    assert p.min_clearance_m >= 0.005 - 1e-9  # the smoother's guarantee (SmoothingConfig)
    assert 2.0 <= p.max_curvature_per_m <= 5.0
    np.testing.assert_allclose(p.poses[0], [0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(p.poses[-1, :2], [0, 3], atol=1e-6)
    assert p.length_m == pytest.approx(p.s[-1])
    assert np.all(np.diff(p.s) >= 0)
    # Curvature is continuous: neighbouring samples (<= 1 cm apart) differ little.
    assert np.abs(np.diff(p.kappa)).max() < 0.5
    # The poses lie on one smooth curve: their discrete curvature (turn angle over
    # spacing) matches the reported curvature, with no kinks.
    d = np.diff(p.poses[:, :2], axis=0)
    ds = np.hypot(d[:, 0], d[:, 1])
    turn = np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
    moving = (ds[1:] > 1e-4) & (ds[:-1] > 1e-4)  # not where it turns in place
    k_discrete = turn[moving] / (0.5 * (ds[1:] + ds[:-1]))[moving]
    assert moving.mean() > 0.99
    assert np.abs(k_discrete - p.kappa[1:-1][moving]).max() < 0.1
    # Arc length agrees with the poses.
    seg = np.hypot(*np.diff(p.poses[:, :2], axis=0).T)
    assert p.s[-1] == pytest.approx(seg.sum(), rel=1e-3)


def test_complex_path_poses_is_cached_verified_and_tangent_aligned():
    poses = complex_path_poses(ROBOT)
    assert complex_path_poses(load_robot("paper")) is poses  # cached per footprint
    assert not poses.flags.writeable
    assert_dense_collision_free(PAPER, ROBOT.footprint, poses)
    d = np.diff(poses[:, :2], axis=0)
    tangent = np.arctan2(d[:, 1], d[:, 0])
    err = np.abs(np.remainder(poses[1:, 2] - tangent + np.pi, 2 * np.pi) - np.pi)
    assert np.median(err) < np.radians(2.0)


@pytest.mark.parametrize(("start", "goal", "err", "text"), [
    ((0.0, -0.3, 0.0), (0.0, 3.0, 0.0), StartOccupied, "start"),
    ((0.0, 0.0, 0.0), (1.0, 1.85, 0.0), GoalOccupied, "goal"),
    ((0.0, 0.0, 0.0), (0.0, 7.0, 0.0), OutsideMap, "goal"),
    ((-3.5, 0.0, 0.0), (0.0, 3.0, 0.0), OutsideMap, "start"),
])
def test_bad_endpoints(start, goal, err, text):
    with pytest.raises(err, match=text):
        plan(PAPER, ROBOT, start, goal)


def test_triangulation_without_fallback_reports_no_path():
    with pytest.raises(NoValidPathCouldBeFound):
        plan(door_map(0.25), ROBOT, (0.5, 0.6, 0.0), (1.5, 0.6, 0.0), planner="triangulation",
             fallback=False)


def test_unknown_planner():
    with pytest.raises(ValueError, match="planner"):
        plan(PAPER, ROBOT, (0, 0, 0), (0, 3, 0), planner="rrt")


def test_triangulation_planner_turns_through_doorway_without_fallback():
    door = 0.295
    m = door_map(door)
    p = plan(m, ROBOT, (0.5, 0.6, 0.0), (1.5, 0.6, 0.0), planner="triangulation",
             fallback=False)
    assert p.planner == "triangulation"
    assert_dense_collision_free(m, ROBOT.footprint, p.poses)
    in_door = np.abs(p.poses[:, 0] - 1.0) < 0.025
    across = footprint_width(ROBOT.footprint, np.pi / 2 - p.poses[in_door, 2])
    assert in_door.any() and np.all(across < door)


CLUTTER = None


def _clutter():
    global CLUTTER
    if CLUTTER is None:
        from triswerve.benchmarks.planning import cluttered_map
        from triswerve.planning.collision import CollisionChecker

        m = cluttered_map(1)
        CLUTTER = (m, CollisionChecker(m, ROBOT.footprint))
    return CLUTTER


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from(["se2", "triangulation"]))
def test_random_queries_give_verified_paths_or_a_planning_error(seed, planner):
    m, ck = _clutter()
    rng = np.random.default_rng(seed)
    ends = []
    while len(ends) < 2:
        p = np.array([rng.uniform(0.3, 5.7), rng.uniform(0.3, 3.7), rng.uniform(-np.pi, np.pi)])
        if ck.clearance(p[None])[0] > 0.02:
            ends.append(p)
    try:
        path = plan(m, ROBOT, ends[0], ends[1], planner=planner, resolution=0.1)
    except PlanningError:
        return  # a named planning failure is an acceptable answer; a bad path is not
    assert_dense_collision_free(m, ROBOT.footprint, path.poses)
    np.testing.assert_allclose(path.poses[0, :2], ends[0][:2], atol=1e-6)
    np.testing.assert_allclose(path.poses[-1, :2], ends[1][:2], atol=1e-6)
