"""``triswerve plan``: output files, and exit codes with one stderr line for failures."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from triswerve.cli import main

ROOM = """
name = "room"
start = [0.5, 0.5, 0.0]
goal = [2.5, 1.5, 1.5707963]
[bounds]
xmin = 0.0
xmax = 3.0
ymin = 0.0
ymax = 2.0
[[obstacles]]
type = "polygon"
vertices = [[1.2, 0.0], [1.4, 0.0], [1.4, 1.2], [1.2, 1.2]]
[[obstacles]]
type = "circle"
center = [2.2, 0.6]
radius = 0.25
"""


@pytest.fixture
def room(tmp_path):
    p = tmp_path / "room.toml"
    p.write_text(ROOM)
    return p


@pytest.mark.parametrize("planner", ["se2", "triangulation"])
def test_plan_writes_csv_json_png(tmp_path, room, planner):
    out = tmp_path / f"out-{planner}"
    rc = main(["plan", "--map", str(room), "--planner", planner, "--resolution", "0.05",
               "--out", str(out)])
    assert rc == 0
    with open(out / "path.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["s", "x", "y", "theta", "kappa"]
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(data[0, 1:3], [0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(data[-1, 1:3], [2.5, 1.5], atol=1e-6)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("length_m", "planning_time_s", "min_clearance_m", "max_curvature_per_m",
                "planner"):
        assert key in summary
    assert summary["min_clearance_m"] >= 0
    assert summary["length_m"] == pytest.approx(data[-1, 0])
    assert (out / "plan.png").stat().st_size > 10_000


@pytest.mark.parametrize(("args", "code", "text"), [
    (["--start", "1.3,0.5,0"], 3, "start pose"),
    (["--goal", "2.2,0.6,0"], 3, "goal pose"),
    (["--goal", "5,1,0"], 3, "outside the map"),
    (["--start", "1,2"], 2, "--start"),
])
def test_plan_failures_exit_codes(tmp_path, room, capsys, args, code, text):
    rc = main(["plan", "--map", str(room), *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == code
    assert len(err) == 1 and text in err[0], err


def test_plan_no_path_exit_3(tmp_path, capsys):
    p = tmp_path / "closed.toml"
    p.write_text(ROOM.replace("[1.2, 1.2]]", "[1.2, 1.2]]").replace(
        "[[1.2, 0.0], [1.4, 0.0], [1.4, 1.2], [1.2, 1.2]]",
        "[[1.2, 0.0], [1.4, 0.0], [1.4, 2.0], [1.2, 2.0]]"))
    rc = main(["plan", "--map", str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3 and len(err) == 1 and "no collision-free path" in err[0]


def test_plan_bad_map_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(ROOM.replace("radius = 0.25", "radius = -1"))
    rc = main(["plan", "--map", str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "obstacles[1].radius" in err[0] and str(p) in err[0]


def _grid_yaml(folder) -> str:
    from PIL import Image

    img = np.full((32, 48), 254, dtype=np.uint8)
    img[:, 23:25] = 0
    img[13:20, 23:25] = 254  # a 35 cm door
    Image.fromarray(img).save(folder / "map.pgm")
    (folder / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\n"
                                     "origin: [0.0, 0.0, 0.0]\n")
    return str(folder / "map.yaml")


def test_plan_on_a_map_yaml_with_a_nav2_footprint(tmp_path):
    # A Nav2 footprint string for the paper robot: a rectangle round its three modules.
    out = tmp_path / "o"
    rc = main(["plan", "--map", _grid_yaml(tmp_path), "--start", "0.4,0.3,0",
               "--goal", "2.0,1.3,1.0", "--footprint", "[[0.17, 0.14], [-0.09, 0.14], "
               "[-0.09, -0.14], [0.17, -0.14]]", "--out", str(out)])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["planner"] == "se2" and summary["min_clearance_m"] >= 0.005


@pytest.mark.parametrize(("footprint", "text"), [
    ("[[0, 0], [1, 0]]", "at least 3 points"),
    ("[[0, 0], [1, 1], [1, 0], [0, 1]]", "--footprint"),  # self-intersecting: not convex
])
def test_plan_bad_footprint_exit_2(tmp_path, capsys, footprint, text):
    rc = main(["plan", "--map", _grid_yaml(tmp_path), "--start", "0.4,0.3,0",
               "--goal", "2.0,1.3,1.0", "--footprint", footprint, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and text in err[0], err


def test_a_footprint_that_leaves_the_wheels_outside_is_refused(tmp_path, capsys):
    rc = main(["plan", "--map", _grid_yaml(tmp_path), "--start", "0.4,0.3,0",
               "--goal", "2.0,1.3,1.0", "--footprint", "[[0.1, 0.08], [-0.1, 0.08], "
               "[-0.1, -0.08], [0.1, -0.08]]", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "outside the footprint" in err[0], err
    assert not (tmp_path / "o").exists()
