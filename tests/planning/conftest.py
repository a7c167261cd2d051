"""Shared helpers for the planning tests."""

from __future__ import annotations

import math

import numpy as np

from triswerve.planning.collision import CollisionChecker
from triswerve.planning.maps import Map, map_from_dict


def door_map(door: float, wall_x: float = 1.0, thickness: float = 0.05,
             height: float = 1.2, width: float = 2.0) -> Map:
    """A room with a wall across it at ``wall_x`` and one doorway ``door`` wide centred at
    mid-height."""
    yc = height / 2
    t = thickness / 2
    return map_from_dict({
        "name": f"door-{door}",
        "bounds": {"xmin": 0.0, "xmax": width, "ymin": 0.0, "ymax": height},
        "obstacles": [
            {"type": "polygon", "vertices": [[wall_x - t, 0.0], [wall_x + t, 0.0],
                                             [wall_x + t, yc - door / 2],
                                             [wall_x - t, yc - door / 2]]},
            {"type": "polygon", "vertices": [[wall_x - t, yc + door / 2],
                                             [wall_x + t, yc + door / 2],
                                             [wall_x + t, height], [wall_x - t, height]]},
        ]}, source=f"door map {door}")


def assert_dense_collision_free(world_map: Map, footprint: np.ndarray, poses: np.ndarray) -> float:
    """Every pose has exact clearance >= 0 and poses are <= 1 cm and <= 1 degree apart;
    returns the minimum clearance [m]."""
    d = np.diff(poses, axis=0)
    assert np.hypot(d[:, 0], d[:, 1]).max() <= 0.01 + 1e-12
    assert np.abs(d[:, 2]).max() <= math.radians(1.0) + 1e-12
    c = CollisionChecker(world_map, footprint).clearance(poses)
    assert c.min() >= 0.0, f"collision: clearance {c.min():.2e} m at pose {poses[np.argmin(c)]}"
    return float(c.min())


def dense_min_clearance(world_map: Map, footprint: np.ndarray, poses: np.ndarray) -> float:
    """Smallest clearance [m] over the straight SE(2) segments between the poses, every
    segment sampled at <= 5 mm and <= 1 degree (no culling)."""
    from triswerve.planning.se2_astar import densify

    dense = densify(poses, 0.005, math.radians(1.0))
    return float(CollisionChecker(world_map, footprint).clearance(dense).min())
