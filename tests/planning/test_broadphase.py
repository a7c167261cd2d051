"""The clearance broad phase: its bounds never exceed the exact clearance, and the checker's
answers through it agree with the exact tests."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.benchmarks.planning import cluttered_map
from triswerve.planning.broadphase import ClearanceBound
from triswerve.planning.collision import CollisionChecker
from triswerve.planning.maps import load_map, map_from_dict
from triswerve.robot.params import load_robot

TRIANGLE = load_robot("paper").footprint
SQUARE = load_robot("swerve4").footprint
SLIVER = np.array([[0.05, -0.02], [0.06, 0.03], [-0.01, 0.04]])  # origin outside it
# Obstacles smaller than the footprint (they fit inside it), and one wider than it.
SMALL = map_from_dict({"name": "small", "bounds": {"xmin": 0, "xmax": 3, "ymin": 0, "ymax": 1.5},
                       "obstacles": [{"type": "circle", "center": [0.5, 0.5], "radius": 0.02},
                                     {"type": "ellipse", "center": [1.0, 0.5],
                                      "radii": [0.03, 0.01], "angle": 0.7},
                                     {"type": "polygon", "vertices": [[1.5, 0.5], [1.52, 0.5],
                                                                      [1.51, 0.53]]},
                                     {"type": "polygon", "vertices": [[0.1, 0.1], [0.9, 0.15],
                                                                      [0.3, 0.3]]}]},
                      source="small obstacles")


def _poses(world_map, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = world_map.bounds
    return np.column_stack([rng.uniform(xmin - 0.1, xmax + 0.1, n),
                            rng.uniform(ymin - 0.1, ymax + 0.1, n), rng.uniform(-7, 7, n)])


@pytest.mark.parametrize("world_map", [load_map("paper"), cluttered_map(3, 40), SMALL],
                         ids=lambda m: m.name)
@pytest.mark.parametrize("footprint", [TRIANGLE, SQUARE, SLIVER], ids=["tri", "sq", "sliver"])
def test_bound_below_exact_and_answers_unchanged(world_map, footprint):
    ck = CollisionChecker(world_map, footprint)
    p = _poses(world_map, 2500, 0)
    exact = ck._clearance(p)
    lb = ClearanceBound(world_map, footprint).lower_bound(p, np.inf)
    # A lower bound where free, <= 0 where the footprint overlaps something.
    assert np.all(lb[exact >= 0] <= exact[exact >= 0] + 1e-12)
    assert np.all(lb[exact < 0] <= 0.0)
    # Useful: it settles most poses 6 cm clear of everything (not a bound of -inf).
    roomy = exact > 0.06
    assert roomy.sum() > 10 and np.mean(lb[roomy] > 0.0) > 0.5
    for margin in (0.0, 0.01, 0.05, 0.12):
        fast, slow = ck.collides(p, margin), ck._collides(p, margin)
        # Never free where the exact test says hit, unless the exact distance keeps the
        # margin (the polygon test with a margin is conservative, the bound is not).
        assert not np.any(fast & ~slow)
        assert np.all(exact[slow & ~fast] >= margin)
        assert np.array_equal(fast[exact < margin], np.ones(int(np.sum(exact < margin)), bool))
    for cap in (0.005, 0.05, 0.3):
        c = ck.clearance(p, cap)
        below = c < cap
        np.testing.assert_allclose(c[below], exact[below], atol=1e-12)
        assert np.all(exact[~below] >= cap - 1e-12)
        assert np.all(c[~below] <= exact[~below] + 1e-12)


def test_clearance_cap_must_be_positive():
    with pytest.raises(ValueError, match="cap"):
        CollisionChecker(SMALL, TRIANGLE).clearance(np.zeros((1, 3)), 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_disc_cover_holds_the_footprint(seed):
    from scipy.spatial import ConvexHull
    from shapely.geometry import Point, Polygon
    from shapely.ops import unary_union

    from triswerve.planning.broadphase import _disc_cover

    pts = np.random.default_rng(seed).uniform(-0.3, 0.3, (8, 2))
    fp = pts[ConvexHull(pts).vertices]  # CCW
    centres, radii = _disc_cover(fp, 6)
    discs = unary_union([Point(*c).buffer(r, 512) for c, r in zip(centres, radii, strict=True)])
    # The 512-gon discs are inscribed (smaller than the discs) by < 2e-5 r.
    assert discs.buffer(1e-5).contains(Polygon(fp))
    assert radii.max() < 0.7 * float(np.max(np.linalg.norm(fp - fp.mean(axis=0), axis=1)))
