"""``triswerve trajectory``: good runs write both files; bad input is exit 2, one line."""

import csv
import os
import subprocess
import sys

import pytest

from triswerve.cli import main
from triswerve.reference import BUILTIN_TRAJECTORIES, TRAJECTORY_COLUMNS

BAD = {
    "nan.csv": ("x,y\n0,0\nnan,1\n", "nan.csv:3"),
    "text.csv": ("x,y\n0,0\n1,abc\n", "text.csv:3"),
    "time.csv": ("t,x,y,theta\n0,0,0,0\n0.1,1,0,0\n0.05,2,0,0\n", "time.csv:4"),
    "one_point.csv": ("x,y\n1,1\n1,1\n1,1\n", "at least 2 distinct points"),
    "columns.csv": ("u,v\n1,2\n", "missing columns x,y"),
    "empty.csv": ("", "empty file"),
}


def _one_error_line(err, *parts):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("triswerve trajectory: error:")
    assert "Traceback" not in err
    for p in parts:
        assert p in lines[0], (p, lines[0])


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_csv_exits_2_with_one_line(tmp_path, capsys, name):
    text, part = BAD[name]
    f = tmp_path / name
    f.write_text(text)
    rc = main(["trajectory", str(f), "--out", str(tmp_path / "out")])
    assert rc == 2
    _one_error_line(capsys.readouterr().err, str(f), part)
    assert not (tmp_path / "out" / "trajectory.csv").exists()


def test_unknown_name_exits_2_listing_builtins(tmp_path, capsys):
    rc = main(["trajectory", "spiral", "--out", str(tmp_path)])
    assert rc == 2
    _one_error_line(capsys.readouterr().err, "unknown trajectory 'spiral'",
                    *BUILTIN_TRAJECTORIES)


def test_bad_speed_exits_2(tmp_path, capsys):
    rc = main(["trajectory", "straight", "--speed", "-1", "--out", str(tmp_path)])
    assert rc == 2
    _one_error_line(capsys.readouterr().err, "--speed")


def test_good_run_writes_csv_and_png(tmp_path, capsys):
    out = tmp_path / "fe"
    rc = main(["trajectory", "figure-eight", "--speed", "1.0", "--out", str(out)])
    assert rc == 0
    summary = capsys.readouterr().out.strip().splitlines()
    assert len(summary) == 1
    for word in ("duration", "length", "max speed", "max |kappa|"):
        assert word in summary[0]
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    data = [[float(v) for v in r] for r in rows[1:]]
    assert len(data) > 100
    assert max(abs(r[4]) for r in data) <= 1.0 + 1e-9  # vx, tangent heading, capped
    png = (out / "trajectory.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_csv_path_through_the_cli(tmp_path, capsys):
    f = tmp_path / "waypoints.csv"
    f.write_text("x,y\n0,0\n1,0.5\n2,0\n3,-0.5\n")
    rc = main(["trajectory", str(f), "--robot", "swerve4", "--out", str(tmp_path / "o")])
    assert rc == 0
    assert (tmp_path / "o" / "trajectory.csv").is_file()
    assert "waypoints.csv" in capsys.readouterr().out


def test_python_m_triswerve_subprocess(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    ok = subprocess.run(
        [sys.executable, "-m", "triswerve", "trajectory", "circle", "--out", str(tmp_path)],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("circle: duration")
    assert (tmp_path / "trajectory.csv").is_file() and (tmp_path / "trajectory.png").is_file()
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n1,oops\n")
    fail = subprocess.run(
        [sys.executable, "-m", "triswerve", "trajectory", str(bad), "--out", str(tmp_path)],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert fail.returncode == 2
    _one_error_line(fail.stderr, "bad.csv:3", "column 'y'", "oops")
