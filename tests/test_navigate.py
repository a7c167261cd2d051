"""``navigate``: plan, track and check the executed footprint on a map, from Python."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from triswerve.navigate import (
    PATH_COLUMNS,
    check_execution,
    navigate,
    navigation_reasons,
    reference_speed,
    save_navigation,
)
from triswerve.planning.collision import footprint_at
from triswerve.planning.maps import PolygonObstacle, load_map, map_from_dict
from triswerve.reference import load_trajectory
from triswerve.robot.params import load_robot

START, GOAL = (0.0, 0.0, 0.0), (0.0, 3.0, 0.0)


def _shapely_min_clearance(world_map, footprint, poses) -> float:
    """Least distance of the footprints to any obstacle or wall by shapely (the ellipses as
    1024-gons, so to within ~2 micrometres); -1 if one overlaps."""
    polys = shapely.polygons(footprint_at(footprint, poses))
    xmin, xmax, ymin, ymax = world_map.bounds
    room = shapely.box(xmin, ymin, xmax, ymax)
    if not shapely.contains(room, polys).all():
        return -1.0
    best = float(shapely.distance(room.exterior, polys).min())
    for ob in world_map.obstacles:
        shape = shapely.Polygon(ob.vertices if isinstance(ob, PolygonObstacle)
                                else ob.boundary(1024))
        if shapely.intersects(shape, polys).any():
            return -1.0
        best = min(best, float(shapely.distance(shape, polys).min()))
    return best


@pytest.fixture(scope="module")
def paper():
    return load_map("paper"), load_robot("paper")


@pytest.fixture(scope="module")
def runs(paper):
    """One navigation per plant (body model), run once for the module's tests."""
    world_map, robot = paper
    return {p: navigate(world_map, robot, START, GOAL, plant=p, model="body", seed=0)
            for p in ("kinematic", "actuated")}


@pytest.mark.parametrize("plant", ["kinematic", "actuated"])
def test_executed_footprint_is_collision_free(runs, paper, plant):
    world_map, robot = paper
    r = runs[plant]
    log, ex = r.tracking.log, r.execution
    assert r.tracking.health.completed and len(log) == len(r.trajectory)
    assert ex.collisions == 0 and ex.collision_free and ex.first_collision_t_s is None
    assert ex.min_clearance_m is not None and ex.min_clearance_m > 0.0
    # An independent oracle: shapely distances from every executed footprint.
    assert ex.min_clearance_m == pytest.approx(_shapely_min_clearance(world_map, robot.footprint,
                                                                      log.true_pose), abs=1e-5)
    i = ex.min_clearance_index
    assert ex.min_clearance_pose == pytest.approx(tuple(log.true_pose[i]), abs=0)
    assert r.healthy and r.reasons == () and r.summary["healthy"] is True


@pytest.mark.parametrize("plant", ["kinematic", "actuated"])
def test_reference_keeps_speed_headroom_and_joins_start_to_goal(runs, paper, plant):
    _, robot = paper
    traj = runs[plant].trajectory
    cap = reference_speed(robot)
    assert cap == pytest.approx(robot.limits.reference_fraction * robot.limits.max_body_speed)
    assert float(traj.speed.max()) <= cap + 1e-9
    # The smoother ends the path on the poses to within nanometres / nanoradians.
    assert np.allclose(traj.states[0], START, atol=1e-6)
    assert np.allclose(traj.states[-1, :2], GOAL[:2], atol=1e-6)
    assert math.remainder(float(traj.states[-1, 2]) - GOAL[2], 2 * math.pi) == pytest.approx(
        0.0, abs=1e-6)


@pytest.mark.parametrize("plant", ["kinematic", "actuated"])
def test_lateral_error_within_10mm(runs, plant):
    # The target for the paper map's route (measured with the limit rows in the
    # QP: 0.0 mm kinematic, 7.6 mm actuated, body model; it was 30.9 mm actuated before).
    assert runs[plant].tracking.metrics.lateral_error_max_m <= 0.010


def test_navigate_equals_plan_then_track_of_path_csv(runs, paper, tmp_path):
    """The written path.csv, loaded as ``track --trajectory path.csv --speed V`` would, is
    the reference navigate tracked."""
    world_map, robot = paper
    r = runs["kinematic"]
    files = save_navigation(tmp_path, r, world_map, robot)
    assert [f.name for f in files] == ["summary.json", "path.csv", "log.csv", "navigate.png"]
    assert (tmp_path / "path.csv").read_text().splitlines()[0] == ",".join(PATH_COLUMNS)
    loaded = load_trajectory(str(tmp_path / "path.csv"), robot, speed=reference_speed(robot))
    assert len(loaded) == len(r.trajectory)
    # path.csv holds round-trip digits: the same reference, bit for bit.
    assert np.array_equal(loaded.states, r.trajectory.states)
    assert np.array_equal(loaded.controls, r.trajectory.controls)
    assert np.array_equal(loaded.t, r.trajectory.t)


def test_summary_sections(runs):
    s = runs["actuated"].summary
    assert {"plan", "trajectory", "tracking", "execution", "healthy", "reasons"} <= set(s)
    assert s["plan"]["planner"] == "se2" and s["plan"]["min_clearance_m"] > 0
    assert s["trajectory"]["max_speed_mps"] <= s["trajectory"]["speed_cap_mps"] + 1e-9
    for key in ("lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg",
                "along_track_error_max_m", "healthy", "guard_activations", "step_time_max_us"):
        assert key in s["tracking"]
    ex = s["execution"]
    assert ex["collisions"] == 0 and ex["min_clearance_m"] > 0
    assert set(ex["min_clearance_at"]) == {"t_s", "x_m", "y_m", "theta_rad", "nearest"}


# -- the execution check on synthetic poses ---------------------------------------------

BOX = map_from_dict({
    "name": "box",
    "bounds": {"xmin": -1.0, "xmax": 3.0, "ymin": -1.0, "ymax": 1.0},
    "obstacles": [{"type": "polygon",
                   "vertices": [[1.0, -0.5], [1.2, -0.5], [1.2, 0.5], [1.0, 0.5]]}],
})


def test_check_counts_poses_that_collide():
    fp = load_robot("paper").footprint  # apex 0.1867 m ahead, base 0.0933 m behind
    x = np.round(np.arange(0.0, 2.0001, 0.01), 10)
    poses = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    t = 0.01 * np.arange(len(x))
    ex = check_execution(BOX, fp, t, poses)
    front, back = float(fp[:, 0].max()), float(-fp[:, 0].min())
    # Overlap exactly while the footprint's x extent [x - back, x + front] meets (1, 1.2).
    expect = (x + front > 1.0) & (x - back < 1.2)
    assert ex.collisions == int(expect.sum()) > 0
    assert np.array_equal(ex.in_collision, expect)
    assert not ex.collision_free
    assert ex.first_collision_t_s == pytest.approx(t[np.argmax(expect)])
    assert ex.min_clearance_m is not None and ex.min_clearance_m < 0
    assert ex.nearest == "obstacle 0 (polygon)"
    # Before the box the clearance is the exact gap from the apex to its face.
    assert ex.clearance[0] == pytest.approx(1.0 - front, abs=1e-12)
    assert ex.poses_within_margin >= ex.collisions


def test_check_skips_non_finite_poses_and_compares_the_reference():
    fp = load_robot("paper").footprint
    poses = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.1, 0.0, 0.0]])
    ref = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]])
    ex = check_execution(BOX, fp, [0.0, 0.01, 0.02], poses, reference_poses=ref)
    assert np.isnan(ex.clearance[1]) and not ex.in_collision[1]
    assert ex.collisions == 1 and ex.min_clearance_index == 2
    assert ex.as_dict()["poses_checked"] == 2
    assert ex.reference_min_clearance_m == pytest.approx(1.0 - 0.2 - fp[:, 0].max(), abs=1e-12)


def test_a_collision_makes_the_navigation_unhealthy(runs):
    fp = load_robot("paper").footprint
    hit = check_execution(BOX, fp, [0.0], [[1.1, 0.0, 0.0]])
    health = runs["kinematic"].tracking.health
    assert health.healthy and navigation_reasons(health, runs["kinematic"].execution) == ()
    reasons = navigation_reasons(health, hit)
    assert len(reasons) == 1 and "collides at 1 poses" in reasons[0]


def test_navigate_takes_a_configured_planner():
    from triswerve.planning.planner import FootprintPlanner, Planner

    room = map_from_dict({"bounds": {"xmin": 0.0, "xmax": 2.0, "ymin": 0.0, "ymax": 1.0}},
                         source="room")
    robot = load_robot("paper")

    class Counting:  # a user's planner: the built-in one, counted
        def __init__(self) -> None:
            self.inner, self.calls = FootprintPlanner(room, robot), 0

        def plan(self, start, goal):
            self.calls += 1
            return self.inner.plan(start, goal)

    mine = Counting()
    assert isinstance(mine, Planner)
    from triswerve import Pose

    result = navigate(room, robot, Pose(0.4, 0.5, 0.0), (1.4, 0.5, 0.0), planner=mine,
                      plant="kinematic", model="body", seed=0)
    assert mine.calls == 1 and result.healthy
    np.testing.assert_allclose(result.plan.poses[-1, :2], [1.4, 0.5], atol=1e-6)
