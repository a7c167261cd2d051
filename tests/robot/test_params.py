"""Robot parameters: built-ins, TOML loading and validation errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from triswerve import RobotParams, load_robot
from triswerve.errors import ConfigError

GOOD = """
name = "tri"
wheel_radius = 0.035
modules = [ { x = 0.15, y = 0.0 }, { x = -0.075, y = 0.13 }, { x = -0.075, y = -0.13 } ]
footprint = [[0.19, 0.0], [-0.09, 0.15], [-0.09, -0.15]]
[limits]
max_body_speed = 1.0
"""


def test_paper_robot_geometry() -> None:
    p = RobotParams.paper()
    assert p.n_modules == 3
    np.testing.assert_allclose(np.linalg.norm(p.module_positions, axis=1), 0.15)
    np.testing.assert_allclose(p.footprint.mean(axis=0), 0.0, atol=1e-12)  # centroid at centre
    assert p.limits.max_body_speed == 1.5
    assert RobotParams.swerve4().n_modules == 4


def test_load_toml(tmp_path: Path) -> None:
    f = tmp_path / "tri.toml"
    f.write_text(GOOD)
    p = load_robot(f)
    assert p.limits.max_body_speed == 1.0
    assert p.limits.max_yaw_rate == 4.0  # default kept


def test_clockwise_footprint_is_reoriented() -> None:
    p = RobotParams(
        name="cw",
        module_positions=[[0.1, 0], [-0.1, 0]],
        wheel_radius=0.05,
        footprint=[[0.2, 0.2], [0.2, -0.2], [-0.2, -0.2], [-0.2, 0.2]],
    )
    x, y = p.footprint[:, 0], p.footprint[:, 1]
    assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace("wheel_radius = 0.035\n", ""), "wheel_radius: missing"),
        (lambda s: s.replace("wheel_radius = 0.035", "wheel_radius = -1"), "wheel_radius"),
        (
            lambda s: s.replace("max_body_speed = 1.0", 'max_body_speed = "fast"'),
            "limits.max_body_speed",
        ),
        (
            lambda s: s.replace("max_body_speed = 1.0", "max_body_speed = -2"),
            "limits.max_body_speed",
        ),
        (lambda s: s.replace("{ x = -0.075, y = -0.13 }", "{ x = -0.075, y = 0.13 }"), "coincide"),
        (
            lambda s: s.replace(", { x = -0.075, y = 0.13 }, { x = -0.075, y = -0.13 }", ""),
            "at least 2 modules",
        ),
        (lambda s: s.replace("{ x = 0.15, y = 0.0 }", "{ x = 0.15 }"), r"modules\[0\]\.y"),
        (lambda s: s.replace("[limits]", "[limits]\nmax_warp = 9"), "limits.max_warp"),
        (lambda s: s.replace("[limits]", "[limits]\nreference_fraction = 1.5"),
         r"limits.reference_fraction: expected a fraction in \(0, 1\]"),
        (
            lambda s: s.replace(
                "[[0.19, 0.0], [-0.09, 0.15], [-0.09, -0.15]]",
                "[[0, 0], [1, 0], [0.2, 0.2], [0, 1]]",
            ),
            "convex",
        ),
        (lambda s: s + "\n[[[", "invalid TOML"),
    ],
)
def test_bad_robot_files_name_the_field(tmp_path: Path, edit, message: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(edit(GOOD))
    with pytest.raises(ConfigError, match=message) as info:
        load_robot(f)
    assert str(f) in str(info.value)


def test_unknown_robot_name() -> None:
    with pytest.raises(ConfigError, match="not a built-in"):
        load_robot("hexapod")
