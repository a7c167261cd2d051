"""SE(2) lattice A*: heading-dependent passage through doorways, and no-path cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_dense_collision_free, door_map

from triswerve.errors import NoValidPathCouldBeFound, PlannerTimedOut
from triswerve.planning.collision import footprint_width, max_width, min_width
from triswerve.planning.planner import plan
from triswerve.planning.se2_astar import LatticeConfig
from triswerve.robot.params import RobotParams, load_robot

ROBOT = load_robot("paper")
FP = ROBOT.footprint
WMIN, _ = min_width(FP)  # 0.2644 m
WMAX = max_width(FP)  # 0.3176 m
# Fine lattice so that the 1-2 cm of lateral slack in the door holds a node.
FINE = {"lattice": LatticeConfig(resolution=0.015, margin=0.003)}


def test_doorway_between_smallest_and_largest_width_is_passed_by_turning():
    door = 0.295
    assert WMIN < door < WMAX
    # Apex first (heading 0) the triangle is 0.30 m wide across the door: it cannot pass.
    assert footprint_width(FP, math.pi / 2) > door
    m = door_map(door)
    path = plan(m, ROBOT, (0.5, 0.6, 0.0), (1.5, 0.6, 0.0), planner="se2", **FINE)
    assert_dense_collision_free(m, FP, path.poses)
    np.testing.assert_allclose(path.poses[-1], [1.5, 0.6, 0.0], atol=1e-6)
    # In the door the robot's width across it (world y) is below the door width, so it
    # has turned away from heading 0.
    in_door = np.abs(path.poses[:, 0] - 1.0) < 0.025
    assert in_door.any()
    across = footprint_width(FP, math.pi / 2 - path.poses[in_door, 2])
    assert np.all(across < door)
    assert np.all(np.abs(np.sin(path.poses[in_door, 2])) > 0.1)


def test_doorway_narrower_than_smallest_width_has_no_path():
    m = door_map(0.25)
    assert 0.25 < WMIN
    with pytest.raises(NoValidPathCouldBeFound):
        plan(m, ROBOT, (0.5, 0.6, 0.0), (1.5, 0.6, 0.0), planner="se2", **FINE)


def test_circle_of_circumradius_does_not_pass_where_triangle_does():
    door = 0.295
    r = ROBOT.circumradius
    assert 2 * r > door  # the disc model would reject the door outright
    # A 48-gon inscribed in the circumcircle: smaller than the disc, still does not pass.
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    disc = RobotParams("disc", ROBOT.module_positions, ROBOT.wheel_radius,
                       np.column_stack([r * np.cos(a), r * np.sin(a)]))
    m = door_map(door)
    with pytest.raises(NoValidPathCouldBeFound):
        plan(m, disc, (0.5, 0.6, 0.0), (1.5, 0.6, 0.0), planner="se2", **FINE)


def test_rotation_in_place_and_strafing():
    # An empty room: pure sideways motion and a half turn are both allowed.
    m = door_map(1.0, height=1.6)
    path = plan(m, ROBOT, (0.4, 0.4, 0.0), (0.4, 1.2, math.pi), planner="se2")
    assert_dense_collision_free(m, FP, path.poses)
    assert path.length_m == pytest.approx(0.8, abs=0.05)
    assert math.remainder(path.poses[-1, 2] - math.pi, 2 * math.pi) == pytest.approx(0, abs=1e-6)


def test_expansion_budget_raises_planner_timed_out():
    m = door_map(1.0)
    with pytest.raises(PlannerTimedOut, match="expansions"):
        plan(m, ROBOT, (0.4, 0.4, 0.0), (1.6, 0.8, 0.0), planner="se2",
             lattice=LatticeConfig(max_expansions=5))


def test_lattice_nodes_free_exactly_when_clearance_at_least_margin():
    # Every shape type (doorway map) and the cluttered benchmark map, against the exact
    # clearance of the footprint at random lattice nodes.
    from triswerve.benchmarks.planning import cluttered_map
    from triswerve.planning.collision import CollisionChecker
    from triswerve.planning.maps import load_map
    from triswerve.planning.se2_astar import build_lattice

    rng = np.random.default_rng(0)
    for m in (load_map("doorway"), cluttered_map(0)):
        cfg = LatticeConfig(resolution=0.05, margin=0.01)
        ck = CollisionChecker(m, FP)
        lat = build_lattice(m, FP, cfg, ck)
        nk, ny, nx = lat.free.shape
        k, j, i = rng.integers(0, nk, 6000), rng.integers(1, ny - 1, 6000), rng.integers(
            1, nx - 1, 6000)
        exact = ck.clearance(np.column_stack([lat.xs[i], lat.ys[j], lat.headings[k]]))
        assert np.all(lat.free[k, j, i] == (exact >= cfg.margin))


def test_minkowski_cobstacle_matches_the_hull_of_vertex_differences():
    from scipy.spatial import ConvexHull

    from triswerve.planning.se2_astar import _minkowski_cobstacle, _point_polygon_signed_distance

    rng = np.random.default_rng(1)
    for t in range(100):
        polys = []
        for _ in range(2):
            pts = rng.normal(size=(int(rng.integers(6, 12)), 2)) * rng.uniform(0.5, 2)
            if t % 3 == 0:
                pts = np.round(pts, 1)  # parallel and axis-aligned edges
            polys.append(pts[ConvexHull(pts).vertices])
        a, b = polys
        pts = (a[:, None] - b[None]).reshape(-1, 2)
        ref = pts[ConvexHull(pts).vertices]
        q = rng.normal(size=(300, 2)) * 3
        np.testing.assert_allclose(_point_polygon_signed_distance(q, _minkowski_cobstacle(a, b)),
                                   _point_polygon_signed_distance(q, ref), atol=1e-12)
