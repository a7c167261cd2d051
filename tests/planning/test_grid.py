"""Occupancy-grid maps: map.yaml reading, exact cell distances, lattice, both planners."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from conftest import assert_dense_collision_free
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from shapely.geometry import Polygon, box

from triswerve.errors import MapError
from triswerve.planning.collision import CollisionChecker, footprint_at
from triswerve.planning.grid import (
    CLEARANCE_CAP_M,
    OccupancyGrid,
    footprint_blocked,
    load_occupancy_grid,
    parse_footprint,
)
from triswerve.planning.maps import load_map
from triswerve.planning.planner import FootprintPlanner
from triswerve.robot.params import load_robot

FP = load_robot("paper").footprint


def write_map(folder, pixels: np.ndarray, resolution: float = 0.05,
              origin=(0.0, 0.0, 0.0), **extra) -> str:
    """A map.yaml + PGM pair (pixels: image rows top first, 0 = black = occupied)."""
    Image.fromarray(pixels.astype(np.uint8), mode="L").save(folder / "map.pgm")
    lines = ["image: map.pgm", f"resolution: {resolution}",
             f"origin: [{origin[0]}, {origin[1]}, {origin[2]}]"]
    lines += [f"{k}: {v}" for k, v in extra.items()]
    (folder / "map.yaml").write_text("\n".join(lines) + "\n")
    return str(folder / "map.yaml")


def door_pixels(door_cells: int, rows: int = 32, cols: int = 48) -> np.ndarray:
    """A room with a 2-cell wall at mid-width and a door of ``door_cells`` at mid-height."""
    img = np.full((rows, cols), 254)
    img[:, cols // 2 - 1:cols // 2 + 1] = 0
    lo = rows // 2 - door_cells // 2
    img[lo:lo + door_cells, cols // 2 - 1:cols // 2 + 1] = 254
    return img


def cells_shape(grid: OccupancyGrid):
    r, c = np.nonzero(grid.occupied)
    x0, y0 = grid.origin
    h = grid.resolution
    return shapely.union_all([box(x0 + j * h, y0 + i * h, x0 + (j + 1) * h, y0 + (i + 1) * h)
                              for i, j in zip(r, c, strict=True)])


def test_map_yaml_thresholds_negate_and_unknown(tmp_path):
    # p = (255 - v) / 255: 1 (occupied), 0.61 (unknown), 0.196 (unknown for ROS 1's
    # free_thresh 0.196, as map_saver writes unknown cells), 0.004 (free).
    px = np.array([[0, 100, 205, 254]])
    g = load_occupancy_grid(write_map(tmp_path, px, origin=(1.0, -2.0, 0.0), free_thresh=0.196))
    assert g.occupied[0].tolist() == [True, True, True, False]
    assert g.origin == (1.0, -2.0) and g.extent == pytest.approx((1.0, 1.2, -2.0, -1.95))
    g = load_occupancy_grid(tmp_path / "map.yaml", unknown_occupied=False)
    assert g.occupied[0].tolist() == [True, False, False, False]
    g = load_occupancy_grid(write_map(tmp_path, px))  # free_thresh 0.25: 205 reads as free
    assert g.occupied[0].tolist() == [True, True, False, False]
    g = load_occupancy_grid(write_map(tmp_path, px, occupied_thresh=0.5), unknown_occupied=False)
    assert g.occupied[0].tolist() == [True, True, False, False]
    g = load_occupancy_grid(write_map(tmp_path, px, negate=1), unknown_occupied=False)
    assert g.occupied[0].tolist() == [False, False, True, True]  # p = v / 255
    # The image's top row is the map's top: row 0 of the grid is the image's last row.
    g = load_occupancy_grid(write_map(tmp_path, np.array([[0], [254]])))
    assert g.occupied[:, 0].tolist() == [False, True]


@pytest.mark.parametrize(("extra", "text"), [
    ({"mode": "raw"}, "mode"), ({"origin_yaw": 1}, None), ({"free_thresh": 0.9}, "free_thresh"),
])
def test_bad_map_yaml_is_named(tmp_path, extra, text):
    path = write_map(tmp_path, np.zeros((2, 2)), **extra)
    if text is None:  # unknown keys are ignored, as the map server does
        load_occupancy_grid(path)
        return
    with pytest.raises(MapError, match=f"map.yaml.*{text}"):
        load_occupancy_grid(path)
    (tmp_path / "map.yaml").write_text("image: nothere.pgm\nresolution: 0.05\norigin: [0,0,1]\n")
    with pytest.raises(MapError, match="yaw"):
        load_occupancy_grid(tmp_path / "map.yaml")


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_grid_distance_is_exact_for_the_cells(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((20, 20)) < 0.08
    grid = OccupancyGrid(occ, 0.05, (-0.3, 0.2))
    cells = cells_shape(grid)
    poses = np.column_stack([rng.uniform(-0.3, 0.7, 40), rng.uniform(0.2, 1.2, 40),
                             rng.uniform(-4, 4, 40)])
    d = grid.signed_distance(footprint_at(FP, poses))
    for k, q in enumerate(footprint_at(FP, poses)):
        poly = Polygon(q)
        if poly.intersection(cells).area > 1e-12:
            assert d[k] < 0
        else:
            assert d[k] == pytest.approx(min(poly.distance(cells), CLEARANCE_CAP_M), abs=1e-9)


def test_lattice_blocking_by_dilation_matches_node_checks():
    rng = np.random.default_rng(3)
    grid = OccupancyGrid(rng.random((30, 30)) < 0.05, 0.05, (0.0, 0.0))
    xs, ys = np.arange(0, 31) * 0.05, np.arange(0, 31) * 0.05  # nodes at cell corners
    for th in (0.0, 0.7, 2.0):
        fp = footprint_at(FP, np.array([0.0, 0.0, th]))[0]
        for margin in (0.0, 0.01):
            blk = footprint_blocked(grid, fp, xs, ys, margin)
            gx, gy = np.meshgrid(xs, ys)
            at = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, th)])
            ref = (grid.signed_distance(footprint_at(FP, at)) < margin).reshape(gx.shape)
            np.testing.assert_array_equal(blk, ref)
    assert footprint_blocked(grid, fp, xs * 0.9, ys, 0.0) is None  # not aligned


@pytest.mark.parametrize("method", ["se2", "triangulation"])
def test_both_planners_pass_a_grid_door(tmp_path, method):
    # 7 cells = 0.35 m door in a 5 cm grid: wider than the triangle's largest width.
    m = load_map(write_map(tmp_path, door_pixels(7)))
    assert m.grid is not None and m.bounds == pytest.approx((0.0, 2.4, 0.0, 1.6))
    path = FootprintPlanner(m, FP, method=method).plan((0.4, 0.3, 0.0), (2.0, 1.3, 1.0))
    assert path.planner == method  # the triangulation follows the cells itself
    assert_dense_collision_free(m, FP, path.poses)
    np.testing.assert_allclose(path.poses[-1, :2], [2.0, 1.3], atol=1e-6)
    cells = cells_shape(m.grid)  # independent: shapely against the occupied squares
    assert min(Polygon(q).distance(cells) for q in footprint_at(FP, path.poses)) == (
        pytest.approx(path.min_clearance_m, abs=2e-3))


def test_toml_map_combines_a_grid_with_obstacles_and_bounds(tmp_path):
    write_map(tmp_path, door_pixels(7))
    (tmp_path / "combined.toml").write_text(
        'grid = "map.yaml"\n[bounds]\nxmin = 0.0\nxmax = 2.4\nymin = 0.0\nymax = 1.6\n'
        '[[obstacles]]\ntype = "circle"\ncenter = [1.8, 0.8]\nradius = 0.1\n')
    m = load_map(tmp_path / "combined.toml")
    assert m.grid is not None and len(m.obstacles) == 1
    ck = CollisionChecker(m, FP)
    d = ck.distances(np.array([[1.8, 0.8, 0.0], [1.2, 0.3, 0.0]]))
    assert d.shape == (2, 3) and d[0, 0] < 0 and d[1, 1] < 0  # circle; the wall cells
    assert ck.describe(1) == "the occupied cells" and ck.describe(2) == "the walls"
    (tmp_path / "bad.toml").write_text('grid = {file = "map.yaml", unknown = "maybe"}\n')
    with pytest.raises(MapError, match=r"bad\.toml: grid\.unknown"):
        load_map(tmp_path / "bad.toml")


def test_nav2_footprint_string():
    fp = parse_footprint("[[0.25, 0.2], [-0.25, 0.2], [-0.25, -0.2], [0.25, -0.2]]")
    assert fp.shape == (4, 2) and math.isclose(fp[0, 0], 0.25)
    for bad in ("[[0, 0], [1, 1]]", "[[0, 0], [1, x], [0, 1]]", "0.3"):
        with pytest.raises(ValueError, match="footprint"):
            parse_footprint(bad)
