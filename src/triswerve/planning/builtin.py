"""The built-in ``complex`` path: a smoothed, verified path on the ``paper`` map."""

from __future__ import annotations

from functools import cache

import numpy as np

from triswerve.planning.maps import load_map
from triswerve.planning.planner import plan
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray


@cache
def _complex_cached(footprint_bytes: bytes, n_vertices: int) -> FloatArray:
    fp = np.frombuffer(footprint_bytes, dtype=float).reshape(n_vertices, 2)
    world_map = load_map("paper")
    robot = RobotParams("footprint", np.array([[0.1, 0.0], [-0.1, 0.0]]), 0.05, fp.copy())
    path = plan(world_map, robot, (0.0, 0.0, 0.0), (0.0, 3.0, 0.0), planner="triangulation")
    out = path.poses.copy()
    out.setflags(write=False)
    return out


def complex_path_poses(params: RobotParams) -> FloatArray:
    """Dense (<= 1 cm, <= 1 degree) smoothed collision-free poses (M, 3) ``[x, y, theta]``
    in {W} on the ``paper`` map from (0, 0, 0) to (0, 3, 0), for this robot's footprint.

    Planned with the free-space triangulation route (headings tangent-aligned, apex
    forward, wherever the footprint fits; the SE(2) lattice takes over if the route cannot
    be verified), smoothed and verified with the exact footprint; theta is continuous.
    Cached per footprint (read-only array).
    """
    fp = np.ascontiguousarray(params.footprint, dtype=float)
    return _complex_cached(fp.tobytes(), int(fp.shape[0]))
