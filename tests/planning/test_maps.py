"""Map files: shapes, windings, H-form, and every validation error naming file and index."""

from __future__ import annotations

import json

import numpy as np
import pytest

from triswerve.errors import MapError
from triswerve.planning.maps import EllipseObstacle, PolygonObstacle, load_map, map_from_dict

BOUNDS = {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 3.0}


def _write(tmp_path, obstacles, name="m.toml"):
    lines = ["[bounds]", "xmin = 0.0", "xmax = 4.0", "ymin = 0.0", "ymax = 3.0"]
    for o in obstacles:
        lines.append("[[obstacles]]")
        for k, v in o.items():
            lines.append(f"{k} = {json.dumps(v)}")
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_builtin_maps_load_with_all_shapes():
    m = load_map("paper")
    kinds = {o.kind for o in m.obstacles}
    assert kinds == {"polygon", "halfspaces", "circle", "ellipse"}
    assert m.start == (0.0, 0.0, 0.0) and m.goal[:2] == (0.0, 3.0)
    xmin, xmax, ymin, ymax = m.bounds
    assert (xmax - xmin, ymax - ymin) == (10.0, 6.0)
    assert load_map("doorway").name == "doorway"


def test_polygon_either_winding_becomes_ccw(tmp_path):
    cw = [[1.0, 1.0], [1.0, 2.0], [2.0, 2.0], [2.0, 1.0]]
    m = load_map(_write(tmp_path, [{"type": "polygon", "vertices": cw},
                                   {"type": "polygon", "vertices": cw[::-1]}]))
    for ob in m.obstacles:
        v = ob.vertices
        area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
        assert area2 == pytest.approx(2.0)


def test_halfspaces_give_the_box():
    m = map_from_dict({"bounds": BOUNDS, "obstacles": [
        {"type": "halfspaces", "A": [[1, 0], [-1, 0], [0, 1], [0, -1]],
         "b": [3.0, -2.5, 1.0, 0.0]}]})
    ob = m.obstacles[0]
    assert isinstance(ob, PolygonObstacle)
    assert sorted(map(tuple, np.round(ob.vertices, 12).tolist())) == [
        (2.5, 0.0), (2.5, 1.0), (3.0, 0.0), (3.0, 1.0)]


def test_json_with_same_structure(tmp_path):
    p = tmp_path / "room.json"
    p.write_text(json.dumps({"name": "room", "bounds": BOUNDS, "obstacles": [
        {"type": "ellipse", "center": [1, 1], "radii": [0.4, 0.2], "angle": 0.5}]}))
    m = load_map(p)
    assert m.name == "room" and isinstance(m.obstacles[0], EllipseObstacle)


BAD = [
    ({"type": "polygon", "vertices": [[1, 1], [2, 1], [1.5, 1.2], [2, 2], [1, 2]]}, "not convex"),
    # A pentagram: every turn is the same way, but it winds twice.
    ({"type": "polygon", "vertices": [[2 + 0.5 * np.cos(a), 1.5 + 0.5 * np.sin(a)]
                                      for a in np.arange(5) * 4 * np.pi / 5]}, "self-intersecting"),
    ({"type": "polygon", "vertices": [[1, 1], [2, 1], [3, 1]]}, "zero area"),
    ({"type": "circle", "center": [1, 1], "radius": 0.0}, "radius"),
    ({"type": "circle", "center": [1, 1], "radius": -0.2}, "radius"),
    ({"type": "ellipse", "center": [1, 1], "radii": [0.3, 0.0]}, "radii"),
    ({"type": "halfspaces", "A": [[1, 0], [-1, 0], [0, 1]], "b": [2, -1, 2]}, "unbounded"),
    ({"type": "halfspaces", "A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, -2, 2, 0]}, "empty"),
    ({"type": "circle", "center": [3.9, 1.0], "radius": 0.3}, "outside the bounds"),
    ({"type": "polygon", "vertices": [[-1, 1], [1, 1], [1, 2]]}, "outside the bounds"),
    ({"type": "triangle", "vertices": [[1, 1], [2, 1], [1, 2]]}, "type"),
    ({"type": "circle", "center": [1, 1]}, "radius: missing"),
]


@pytest.mark.parametrize(("bad", "expect"), BAD)
def test_map_errors_name_file_index_and_field(tmp_path, bad, expect):
    good = {"type": "circle", "center": [0.5, 0.5], "radius": 0.1}
    bad = {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v) for k, v in bad.items()}
    bad = json.loads(json.dumps(bad, default=float))
    p = _write(tmp_path, [good, bad])
    with pytest.raises(MapError) as e:
        load_map(p)
    msg = str(e.value)
    assert str(p) in msg and "obstacles[1]" in msg and expect in msg, msg


def test_unknown_builtin_and_bad_toml(tmp_path):
    with pytest.raises(MapError, match="not a built-in"):
        load_map("nope")
    p = tmp_path / "x.toml"
    p.write_text("bounds = [")
    with pytest.raises(MapError, match="invalid TOML"):
        load_map(p)
    with pytest.raises(MapError, match="bounds: expected xmin < xmax"):
        map_from_dict({"bounds": {"xmin": 1, "xmax": 0, "ymin": 0, "ymax": 1}})
