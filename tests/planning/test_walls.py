"""The walls are an obstacle for ``collides`` itself (not only through ``clearance``): a
footprint a few millimetres past any wall collides, one a few millimetres inside does not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from triswerve.planning.collision import CollisionChecker
from triswerve.planning.maps import map_from_dict
from triswerve.robot.params import RobotParams

ROOM = map_from_dict({"name": "room",
                      "bounds": {"xmin": 0.0, "xmax": 2.0, "ymin": 0.0, "ymax": 1.5}})


@pytest.mark.parametrize("robot", [RobotParams.paper(), RobotParams.swerve4()])
@pytest.mark.parametrize("theta", [0.0, 0.7, -2.1])
@pytest.mark.parametrize("wall", ["xmin", "xmax", "ymin", "ymax"])
def test_footprint_past_a_wall_collides(robot: RobotParams, theta: float, wall: str) -> None:
    fp = np.asarray(robot.footprint, dtype=float)
    c, s = math.cos(theta), math.sin(theta)
    pts = fp @ np.array([[c, s], [-s, c]])  # the footprint turned by theta, about the origin
    axis = 0 if wall.startswith("x") else 1
    xmin, xmax, ymin, ymax = ROOM.bounds
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    checker = CollisionChecker(ROOM, fp)
    for depth, expected in ((0.005, True), (-0.005, False)):  # 5 mm past / inside
        pose = np.array([centre[0], centre[1], theta])
        if wall.endswith("min"):
            pose[axis] = ROOM.bounds[2 * axis] - pts[:, axis].min() - depth
        else:
            pose[axis] = ROOM.bounds[2 * axis + 1] - pts[:, axis].max() + depth
        assert bool(checker.collides(pose[None])[0]) is expected, (wall, depth)
        # With a margin larger than the gap the clear pose collides too.
        if not expected:
            assert bool(checker.collides(pose[None], margin=0.01)[0])
