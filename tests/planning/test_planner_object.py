"""FootprintPlanner: configured once, reused; options honoured or rejected; names itself."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_dense_collision_free

import triswerve.planning.planner as planner_mod
from triswerve.errors import NoValidPathCouldBeFound
from triswerve.planning.maps import load_map
from triswerve.planning.planner import FootprintPlanner, PlannedPath, Planner, plan
from triswerve.planning.se2_astar import LatticeConfig
from triswerve.robot.params import load_robot
from triswerve.types import Pose

ROBOT = load_robot("paper")
PAPER = load_map("paper")


@pytest.fixture(scope="module")
def se2() -> FootprintPlanner:
    return FootprintPlanner(PAPER, ROBOT)


def test_planner_reuses_its_lattice_and_takes_poses(se2):
    a = se2.plan(Pose(0.0, 0.0, 0.0), Pose(0.0, 3.0, 0.0))
    lat = se2.lattice()
    b = se2.plan((0.0, 0.0, 0.0), [0.0, 3.0, 0.0])
    assert se2.lattice() is lat  # built once, reused by the second plan
    np.testing.assert_array_equal(a.poses, b.poses)
    assert a.planner == "se2"
    assert_dense_collision_free(PAPER, ROBOT.footprint, a.poses)
    # Another query on the same planner: ends where asked.
    c = se2.plan(Pose(4.0, 1.5, 1.0), Pose(0.0, 0.0, 0.0))
    np.testing.assert_allclose(c.poses[0], [4.0, 1.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(c.poses[-1, :2], [0.0, 0.0], atol=1e-9)
    assert se2.lattice() is lat


def test_builtin_and_user_planners_satisfy_the_protocol(se2):
    class Straight:
        def plan(self, start, goal) -> PlannedPath:
            raise NotImplementedError

    assert isinstance(se2, Planner)
    assert isinstance(Straight(), Planner)


def test_bad_pose_is_named():
    with pytest.raises(ValueError, match="goal"):
        plan(PAPER, ROBOT, (0, 0, 0), (0, 3))


def test_given_options_are_honoured_and_conflicts_rejected(monkeypatch):
    with pytest.raises(ValueError, match="resolution"):
        plan(PAPER, ROBOT, (0, 0, 0), (0, 3, 0), resolution=0.05,
             lattice=LatticeConfig(resolution=0.1))
    with pytest.raises(ValueError, match="heading_bins"):
        plan(PAPER, ROBOT, (0, 0, 0), (0, 3, 0), heading_bins=36,
             lattice=LatticeConfig(heading_bins=24))
    seen = []

    class Spy(FootprintPlanner):
        def plan(self, start, goal):
            seen.append(self.lattice_config)
            raise NoValidPathCouldBeFound("spy")

    monkeypatch.setattr(planner_mod, "FootprintPlanner", Spy)
    for kwargs, want in (({"lattice": LatticeConfig(resolution=0.1, margin=0.02)},
                          LatticeConfig(resolution=0.1, margin=0.02)),
                         ({"resolution": 0.1}, LatticeConfig(resolution=0.1)),
                         ({"resolution": 0.1, "lattice": LatticeConfig(resolution=0.1,
                                                                        heading_bins=24)},
                          LatticeConfig(resolution=0.1, heading_bins=24)),
                         ({}, LatticeConfig())):
        with pytest.raises(NoValidPathCouldBeFound):
            plan(PAPER, ROBOT, (0, 0, 0), (0, 3, 0), **kwargs)
        assert seen[-1] == want


@pytest.mark.parametrize("kwargs", [{"resolution": 0.0}, {"heading_bins": 0},
                                    {"margin": -0.01}, {"heuristic_weight": 0.5},
                                    {"resolution": float("nan")}])
def test_lattice_config_is_valid_once_constructed(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        LatticeConfig(**kwargs)


def test_result_names_the_fallback(monkeypatch):
    tri = FootprintPlanner(PAPER, ROBOT, method="triangulation")

    def no_route(*args, **kwargs):
        raise NoValidPathCouldBeFound("no route")

    monkeypatch.setattr(planner_mod, "_triangulation_raw", no_route)
    p = tri.plan((0, 0, 0), (0, 3, 0))
    assert p.planner == "triangulation+se2"
    assert_dense_collision_free(PAPER, ROBOT.footprint, p.poses)
    strict = FootprintPlanner(PAPER, ROBOT, method="triangulation", fallback=False)
    with pytest.raises(NoValidPathCouldBeFound):
        strict.plan((0, 0, 0), (0, 3, 0))


def test_result_names_the_lattice_when_smoothing_the_route_failed(monkeypatch):
    real = planner_mod.smooth_path
    calls = []

    def fail_first(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            raise NoValidPathCouldBeFound("smoothing")
        return real(*args, **kwargs)

    monkeypatch.setattr(planner_mod, "smooth_path", fail_first)
    p = FootprintPlanner(PAPER, ROBOT, method="triangulation").plan((0, 0, 0), (0, 3, 0))
    assert p.planner == "triangulation+se2" and len(calls) == 2


def test_planned_path_to_trajectory(se2):
    p = se2.plan((0, 0, 0), (0, 3, 0))
    traj = p.to_trajectory(ROBOT, speed=0.5, dt=0.02, name="mine")
    assert traj.name == "mine" and traj.dt == 0.02
    np.testing.assert_allclose(traj.states[0], p.poses[0], atol=1e-6)
    np.testing.assert_allclose(traj.states[-1], p.poses[-1], atol=1e-6)
    assert traj.s[-1] == pytest.approx(p.length_m, rel=1e-3)
    assert np.hypot(traj.controls[:, 0], traj.controls[:, 1]).max() <= 0.5 + 1e-9
