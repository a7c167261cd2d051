"""Every command that takes ``--robot`` rejects a bad robot file with one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from triswerve.cli import main

GOOD = """
wheel_radius = 0.035
modules = [ { x = 0.15, y = 0.0 }, { x = -0.075, y = 0.13 }, { x = -0.075, y = -0.13 } ]
footprint = [[0.19, 0.0], [-0.09, 0.15], [-0.09, -0.15]]
"""

BAD = {
    "missing": (GOOD.replace("wheel_radius = 0.035\n", ""), "wheel_radius: missing"),
    "negative": (GOOD.replace("0.035", "-0.035"), "wheel_radius: expected a positive"),
    "non-numeric": (GOOD.replace("x = 0.15", 'x = "front"'), "modules[0].x: expected a finite"),
    "coincident": (GOOD.replace("y = -0.13", "y = 0.13"), "coincide"),
    "one module": (
        GOOD.replace(", { x = -0.075, y = 0.13 }, { x = -0.075, y = -0.13 }", ""),
        "at least 2 modules",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize(
    "command",
    [
        ["trajectory", "straight"],
        ["track", "--trajectory", "straight", "--controller", "mpc"],
        ["plan", "--map", "paper"],
    ],
    ids=["trajectory", "track", "plan"],
)
def test_bad_robot_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str], case: str
) -> None:
    text, message = BAD[case]
    robot = tmp_path / "robot.toml"
    robot.write_text(text)
    out = tmp_path / "out"
    rc = main([*command, "--robot", str(robot), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1, err
    assert str(robot) in err[0] and message in err[0]
    assert not out.exists()


def test_good_robot_file_is_used(tmp_path: Path) -> None:
    robot = tmp_path / "robot.toml"
    robot.write_text(GOOD + "\n[limits]\nmax_body_speed = 0.5\n")
    rc = main(["trajectory", "straight", "--robot", str(robot), "--out", str(tmp_path / "o")])
    assert rc == 0
    rows = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[1:]
    assert max(float(r.split(",")[4]) for r in rows) <= 0.5 + 1e-9
