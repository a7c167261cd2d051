"""Free-space triangulation: free triangles, width-checked route, funnel inside the corridor."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import door_map
from shapely.geometry import LineString, Polygon
from shapely.ops import unary_union

from triswerve.errors import NoValidPathCouldBeFound
from triswerve.planning.collision import min_width
from triswerve.planning.maps import load_map
from triswerve.planning.triangulation import find_route, obstacle_polygons, triangulate_free_space
from triswerve.robot.params import load_robot

FP = load_robot("paper").footprint


@pytest.fixture(scope="module")
def paper():
    m = load_map("paper")
    return m, triangulate_free_space(m)


def test_triangles_are_free_and_cover_most_of_the_free_space(paper):
    m, ft = paper
    tris = [Polygon(ft.points[t]) for t in ft.triangles]
    cover = unary_union(tris)
    obstacles = unary_union([Polygon(p) for p in obstacle_polygons(m)])
    assert cover.intersection(obstacles).area < 1e-9
    xmin, xmax, ymin, ymax = m.bounds
    free_area = (xmax - xmin) * (ymax - ymin) - obstacles.area
    assert cover.area > 0.97 * free_area
    # Neighbour links are symmetric.
    for t, row in enumerate(ft.neighbors):
        for n in row[row >= 0]:
            assert t in ft.neighbors[n]


def test_route_edges_wider_than_smallest_width_and_funnel_stays_inside(paper):
    _m, ft = paper
    route = find_route(ft, np.array([0.0, 0.0]), np.array([0.0, 3.0]), FP)
    wmin, _ = min_width(FP)
    assert route.required_width == pytest.approx(wmin + 0.02)
    assert route.min_portal_width >= route.required_width
    corridor = unary_union([Polygon(ft.points[ft.triangles[t]]) for t in route.triangles])
    assert corridor.buffer(1e-9).contains(LineString(route.polyline))
    np.testing.assert_allclose(route.polyline[[0, -1]], [[0.0, 0.0], [0.0, 3.0]])
    # String pulling shortens the path a lot relative to the triangle chain.
    assert np.sum(np.linalg.norm(np.diff(route.polyline, axis=0), axis=1)) < 21.0


def test_route_rejects_door_narrower_than_smallest_width():
    m = door_map(0.25)
    ft = triangulate_free_space(m, spacing=0.05)
    with pytest.raises(NoValidPathCouldBeFound, match="smallest width"):
        find_route(ft, np.array([0.5, 0.6]), np.array([1.5, 0.6]), FP)
    # The same door is open to a route when it is wide enough.
    m2 = door_map(0.40)
    route = find_route(triangulate_free_space(m2, spacing=0.05), np.array([0.5, 0.6]),
                       np.array([1.5, 0.6]), FP)
    assert route.min_portal_width >= route.required_width
