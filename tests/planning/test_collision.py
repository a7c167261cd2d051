"""Exact footprint collision and clearance against shapely and brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull
from shapely import affinity
from shapely.geometry import MultiPoint, Point, Polygon

from triswerve.errors import MapError
from triswerve.planning.collision import (
    CollisionChecker,
    convex_polygons_signed_distance,
    footprint_at,
    footprint_width,
    max_width,
    min_width,
    polygon_ellipse_signed_distance,
)
from triswerve.planning.maps import EllipseObstacle, Map, PolygonObstacle, convex_polygon_ccw
from triswerve.robot.params import load_robot

FP = load_robot("paper").footprint
FP4 = load_robot("swerve4").footprint
UNIT = Point(0.0, 0.0).buffer(1.0, 2048)  # 8192-gon: within 2e-7 of the unit circle


def _ellipse_shape(e: EllipseObstacle):
    g = affinity.scale(UNIT, float(e.radii[0]), float(e.radii[1]), origin=(0, 0))
    g = affinity.rotate(g, e.angle, origin=(0, 0), use_radians=True)
    return affinity.translate(g, float(e.center[0]), float(e.center[1]))


coord = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def scene(draw):
    pts = np.array(draw(st.lists(st.tuples(coord, coord), min_size=3, max_size=8)))
    hull = MultiPoint([tuple(p) for p in pts]).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 1e-3:
        hull = Polygon([(0, 0), (0.5, 0), (0, 0.4)])
    try:
        v = convex_polygon_ccw(np.array(hull.exterior.coords)[:-1], "hull")
    except MapError:  # near-degenerate hulls (repeated or collinear points)
        v = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.4]])
    e = EllipseObstacle(np.array([draw(coord), draw(coord)]),
                        np.array([draw(st.floats(0.05, 0.6)), draw(st.floats(0.05, 0.6))]),
                        draw(st.floats(-3.2, 3.2)))
    poses = np.array(draw(st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2),
                                             st.floats(-4, 4)), min_size=1, max_size=12)))
    fp = draw(st.sampled_from([FP, FP4]))
    return v, e, poses, fp


@settings(max_examples=120, deadline=None)
@given(scene())
def test_distance_and_overlap_match_shapely(case):
    v, e, poses, fp = case
    m = Map("t", (-5.0, 5.0, -5.0, 5.0), (PolygonObstacle(v), e))
    ck = CollisionChecker(m, fp)
    d = ck.distances(poses)
    hit = ck.collides(poses)
    shapes = [Polygon(v), _ellipse_shape(e)]
    for k, q in enumerate(footprint_at(fp, poses)):
        robot = Polygon(q)
        for j, g in enumerate(shapes):
            ref = robot.distance(g)
            overlap = robot.intersection(g).area > 1e-10
            tol = 1e-9 if j == 0 else 1e-6  # the shapely ellipse is a polygon
            if ref > tol:
                assert d[k, j] == pytest.approx(ref, abs=tol)
                assert not overlap
            if overlap:
                assert d[k, j] < 0
        assert bool(hit[k]) == bool((d[k] < 0).any()) or np.abs(d[k]).min() < 1e-6


@settings(max_examples=60, deadline=None)
@given(scene())
def test_polygon_penetration_depth_is_exact(case):
    v, _, poses, fp = case
    m = Map("t", (-5.0, 5.0, -5.0, 5.0), (PolygonObstacle(v),))
    d = CollisionChecker(m, fp).distances(poses)[:, 0]
    # Brute force: the smallest translation separating them is the smallest overlap of the
    # projections over all directions.
    phi = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    u = np.stack([np.cos(phi), np.sin(phi)], 1)
    for k, q in enumerate(footprint_at(fp, poses)):
        if d[k] < -1e-9:
            a, b = q @ u.T, v @ u.T
            overlap = np.minimum(a.max(0) - b.min(0), b.max(0) - a.min(0))
            assert -d[k] <= overlap.min() + 1e-12, (float(-d[k]), float(overlap.min()))
            assert -d[k] == pytest.approx(overlap.min(), abs=1e-3)


def test_walls_clearance_brute_force():
    m = Map("t", (0.0, 2.0, 0.0, 1.0), ())
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-0.2, 2.2, 300), rng.uniform(-0.2, 1.2, 300),
                             rng.uniform(-4, 4, 300)])
    d = CollisionChecker(m, FP).clearance(poses)
    for k, q in enumerate(footprint_at(FP, poses)):
        ref = min(q[:, 0].min(), 2.0 - q[:, 0].max(), q[:, 1].min(), 1.0 - q[:, 1].max())
        assert d[k] == pytest.approx(ref, abs=1e-12)


def test_margin_test_is_conservative():
    m = Map("t", (-3.0, 3.0, -3.0, 3.0), (PolygonObstacle(np.array([[0, 0], [1, 0], [0.5, 0.8]])),
                                          EllipseObstacle(np.array([-1.0, 1.0]),
                                                          np.array([0.5, 0.2]), 0.4)))
    rng = np.random.default_rng(2)
    poses = np.column_stack([rng.uniform(-2, 2, 3000), rng.uniform(-1, 2, 3000),
                             rng.uniform(-4, 4, 3000)])
    ck = CollisionChecker(m, FP)
    d = ck.clearance(poses)
    for margin in (0.0, 0.02, 0.1):
        hit = ck.collides(poses, margin)
        assert np.all(hit[d < margin])  # never misses a pose closer than the margin
    # Ellipses alone: the margin test is exact (the scaled-ellipse prefilter drops none).
    ell = CollisionChecker(Map("e", m.bounds, m.obstacles[1:]), FP)
    d = ell.clearance(poses)
    for margin in (0.0, 0.02, 0.1):
        wrong = ell.collides(poses, margin) != (d < margin)
        assert np.all(np.abs(d[wrong] - margin) < 1e-9)


def test_footprint_widths():
    w, phi = min_width(FP)
    brute = footprint_width(FP, np.linspace(0, np.pi, 200001))
    assert w <= brute.min() + 1e-15
    assert w == pytest.approx(brute.min(), abs=1e-5)
    assert w == pytest.approx(0.084 / np.hypot(0.28, 0.15), abs=1e-4)  # 2 area / long side
    assert max_width(FP) == pytest.approx(brute.max(), abs=1e-9)
    assert footprint_width(FP, phi) == pytest.approx(w)


def test_batched_checker_matches_single_obstacle_functions_on_many_shapes():
    # Several ellipses, circles and polygons at once (the batched code paths).
    rng = np.random.default_rng(3)
    obs = []
    for i in range(12):
        c = rng.uniform(-2, 2, 2)
        if i % 3 == 0:
            obs.append(EllipseObstacle(c, rng.uniform(0.1, 0.4, 2), float(rng.uniform(0, 3))))
        elif i % 3 == 1:
            r = float(rng.uniform(0.1, 0.3))
            obs.append(EllipseObstacle(c, np.array([r, r]), 0.0, "circle"))
        else:
            obs.append(PolygonObstacle(c + np.array([[0, 0], [0.3, 0], [0.1, 0.25]])))
    m = Map("t", (-3.0, 3.0, -3.0, 3.0), tuple(obs))
    poses = np.column_stack([rng.uniform(-2.5, 2.5, 400), rng.uniform(-2.5, 2.5, 400),
                             rng.uniform(-4, 4, 400)])
    ck = CollisionChecker(m, FP)
    d = ck.distances(poses)
    polys = footprint_at(FP, poses)
    for j, ob in enumerate(obs):
        if isinstance(ob, PolygonObstacle):
            ref = convex_polygons_signed_distance(polys, ob.vertices)
        else:
            ref = polygon_ellipse_signed_distance(polys, ob)
        sep = ref > 0
        np.testing.assert_allclose(d[sep, j], ref[sep], atol=1e-9)
        assert np.all((d[:, j] < 0) == (ref < 0))
    full = d.min(axis=1)
    cl = ck.clearance(poses)
    free = full >= 0
    np.testing.assert_allclose(cl[free], full[free], atol=1e-12)
    assert np.all((cl < 0) == (full < 0))
    assert np.all(ck.collides(poses) == (full < 0))


def test_margin_test_with_many_polygons_never_misses_and_flags_only_near_poses():
    # The pair-pruned SAT path (several polygons, bounding boxes overlapping).
    rng = np.random.default_rng(5)
    obs = []
    for _ in range(10):
        pts = rng.uniform(-2, 2, 2) + rng.uniform(-0.4, 0.4, (8, 2))
        obs.append(PolygonObstacle(pts[ConvexHull(pts).vertices]))
    m = Map("t", (-3.0, 3.0, -3.0, 3.0), tuple(obs))
    poses = np.column_stack([rng.uniform(-2.5, 2.5, 3000), rng.uniform(-2.5, 2.5, 3000),
                             rng.uniform(-4, 4, 3000)])
    ck = CollisionChecker(m, FP)
    d = ck.distances(poses).min(axis=1)
    for margin in (0.0, 0.03, 0.12):
        hit = ck.collides(poses, margin)
        assert np.all(hit[d < margin])
        # SAT is conservative, but never flags a pose farther than the margin plus the
        # footprint's circumradius from everything.
        assert not np.any(hit[d >= margin + ck.radius])
        if margin == 0.0:
            assert np.all(hit == (d < 0))
