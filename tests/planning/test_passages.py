"""Narrow passages: every door the footprint passes with the margin + 5 mm is found on the
default settings, by both planners; doors narrower than its smallest width are not.

The doors are random (width, wall thickness, wall orientation, door offset) and so are
the footprints (the paper's triangle, rectangles, the 4-module robot).  Whether a door is
passable is decided independently with shapely: passable when the footprint, turned so
that its narrowest width (from a fine scan of its projections) lies across the door and
centred on it, sweeps straight through with the margin + 5 mm to spare; impassable
when its smallest width exceeds the door (a convex body cannot pass a slit narrower than
its minimum width, however it turns).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from conftest import assert_dense_collision_free
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from triswerve.errors import PlanningError
from triswerve.planning.maps import Map, map_from_dict
from triswerve.planning.planner import FootprintPlanner
from triswerve.planning.se2_astar import LatticeConfig
from triswerve.robot.params import load_robot

MARGIN = LatticeConfig().margin
BOUNDS = (0.0, 3.0, 0.0, 2.4)
CENTRE = np.array([1.5, 1.2])


def _footprint(kind: str, a: float, b: float) -> np.ndarray:
    if kind == "triangle":
        return load_robot("paper").footprint
    if kind == "swerve4":
        return load_robot("swerve4").footprint
    return np.array([[a, b], [-a, b], [-a, -b], [a, -b]]) / 2


def _door_map(width: float, thickness: float, alpha: float, offset: float) -> Map:
    """A wall through the room's centre, normal (cos alpha, sin alpha), with one door
    ``width`` wide ``offset`` along the wall from the centre."""
    u = np.array([math.cos(alpha), math.sin(alpha)])
    v = np.array([-u[1], u[0]])
    room = box(BOUNDS[0], BOUNDS[2], BOUNDS[1], BOUNDS[3])
    obstacles = []
    for lo, hi in ((offset + width / 2, 10.0), (-10.0, offset - width / 2)):
        c = CENTRE + v * (lo + hi) / 2
        half = np.array([thickness / 2 * u, (hi - lo) / 2 * v])
        quad = Polygon([c - half[0] - half[1], c + half[0] - half[1], c + half[0] + half[1],
                        c - half[0] + half[1]])
        piece = quad.intersection(room)
        obstacles.append({"type": "polygon",
                          "vertices": np.asarray(piece.exterior.coords)[:-1].tolist()})
    return map_from_dict({"bounds": dict(zip(("xmin", "xmax", "ymin", "ymax"), BOUNDS,
                                             strict=True)),
                          "obstacles": obstacles}, source="door")


def _placed(fp: np.ndarray, x: float, y: float, th: float) -> Polygon:
    c, s = math.cos(th), math.sin(th)
    return Polygon(fp @ np.array([[c, s], [-s, c]]) + [x, y])


def _narrowest(fp: np.ndarray) -> tuple[float, float]:
    """Smallest width of the footprint and the body direction across which it is
    attained, by a fine scan of projections (independent of triswerve's min_width; the
    scan's minimum exceeds the true one by under 0.01 mm)."""
    phi = np.linspace(0.0, math.pi, 20001)
    w = np.ptp(fp @ np.stack([np.cos(phi), np.sin(phi)]), axis=0)
    i = int(np.argmin(w))
    return float(w[i]), float(phi[i])


def _passable_straight(m: Map, fp: np.ndarray, alpha: float, offset: float,
                       spare: float) -> bool:
    """Shapely's verdict: the footprint turned to put its narrowest width across the door,
    centred on it, swept straight through keeps ``spare`` from the walls."""
    _, phi = _narrowest(fp)
    u = np.array([math.cos(alpha), math.sin(alpha)])
    v = np.array([-u[1], u[0]])
    th = alpha + math.pi / 2 - phi  # body direction phi along v (the wall's direction)
    placed = _placed(fp, 0.0, 0.0, th)
    pv = np.asarray(placed.exterior.coords) @ v
    mid = CENTRE + (offset - 0.5 * (pv.max() + pv.min())) * v
    a, b = mid - 0.6 * u, mid + 0.6 * u
    sweep = shapely.convex_hull(shapely.union(_placed(fp, *a, th), _placed(fp, *b, th)))
    walls = [Polygon(o.vertices) for o in m.polygons]
    return all(sweep.distance(w) >= spare for w in walls)


def _ends(m: Map, fp: np.ndarray, alpha: float, rng: np.random.Generator
          ) -> tuple[np.ndarray, np.ndarray]:
    u = np.array([math.cos(alpha), math.sin(alpha)])
    s = np.array([*(CENTRE - 0.8 * u), rng.uniform(-math.pi, math.pi)])
    g = np.array([*(CENTRE + 0.8 * u), rng.uniform(-math.pi, math.pi)])
    return s, g


@settings(max_examples=10, deadline=None)
@given(kind=st.sampled_from(["triangle", "rectangle", "swerve4"]),
       a=st.floats(0.25, 0.45), b=st.floats(0.15, 0.3), extra=st.floats(0.0, 0.04),
       thickness=st.floats(0.02, 0.25), alpha=st.floats(-0.6, 0.6),
       offset=st.floats(-0.2, 0.2), seed=st.integers(0, 2**31 - 1),
       method=st.sampled_from(["se2", "triangulation"]))
# Found by this test in CI: the 4-module robot rotating in place by the jamb came 0.65 mm
# into the wall between the lattice's 1-degree samples (the edge check is continuous now).
@example(kind="swerve4", a=0.25, b=0.25, extra=0.0390625, thickness=0.154296875, alpha=0.0,
         offset=-0.0625, seed=0, method="se2")
def test_doors_passable_with_margin_and_5mm_are_found(kind, a, b, extra, thickness, alpha,
                                                      offset, seed, method):
    fp = _footprint(kind, a, b)
    wmin, _ = _narrowest(fp)
    width = wmin + 2 * (MARGIN + 0.005) + extra
    m = _door_map(width, thickness, alpha, offset)
    assert _passable_straight(m, fp, alpha, offset, MARGIN + 0.005 - 1e-6)
    s, g = _ends(m, fp, alpha, np.random.default_rng(seed))
    path = FootprintPlanner(m, fp, method=method).plan(s, g)
    assert_dense_collision_free(m, fp, path.poses)
    np.testing.assert_allclose(path.poses[-1, :2], g[:2], atol=1e-6)


@settings(max_examples=4, deadline=None)
@given(kind=st.sampled_from(["triangle", "rectangle", "swerve4"]),
       a=st.floats(0.25, 0.45), b=st.floats(0.15, 0.3), short=st.floats(0.003, 0.03),
       thickness=st.floats(0.02, 0.25), alpha=st.floats(-0.6, 0.6),
       method=st.sampled_from(["se2", "triangulation"]))
def test_doors_narrower_than_the_smallest_width_are_not_passed(kind, a, b, short, thickness,
                                                                alpha, method):
    fp = _footprint(kind, a, b)
    wmin, _ = _narrowest(fp)
    m = _door_map(wmin - short, thickness, alpha, 0.0)
    s, g = _ends(m, fp, alpha, np.random.default_rng(0))
    with pytest.raises(PlanningError):
        FootprintPlanner(m, fp, method=method).plan(s, g)
