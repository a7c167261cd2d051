"""``triswerve navigate`` end to end (in-process): files, summary and exit statuses."""

from __future__ import annotations

import csv
import itertools
import json

import pytest

from triswerve.cli import main

BASE = ["navigate", "--map", "paper", "--plant", "kinematic"]


def test_navigate_writes_summary_path_log_and_figure(tmp_path, capsys):
    out = tmp_path / "nav"
    rc = main([*BASE, "--start", "0,0,0", "--goal", "0,3,0", "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    s = json.loads((out / "summary.json").read_text())
    assert s["healthy"] is True and s["reasons"] == []
    assert (s["map"], s["start"], s["goal"]) == ("paper", [0.0, 0.0, 0.0], [0.0, 3.0, 0.0])
    assert s["tracking"]["plant"] == "kinematic" and s["tracking"]["controller"] == "dmpc"
    assert s["execution"]["collisions"] == 0 and s["execution"]["min_clearance_m"] > 0
    with open(out / "path.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["s", "x", "y", "theta", "kappa"]
    assert len(rows) - 1 == s["plan"]["n_poses"]
    assert len((out / "log.csv").read_text().splitlines()) == s["tracking"]["steps"] + 1
    assert (out / "navigate.png").read_bytes()[:4] == b"\x89PNG"
    assert "executed" in captured.out and "lateral" in captured.out
    assert "steps" in captured.err  # progress


def test_goal_inside_an_obstacle_exits_3(tmp_path, capsys):
    out = tmp_path / "nav"
    rc = main([*BASE, "--start", "0,0,0", "--goal", "3,2.2,0", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3
    assert len(err) == 1 and err[0].startswith("triswerve navigate: error: goal pose")
    assert not (out / "summary.json").exists()


@pytest.mark.parametrize("start", ["0,0", "a,b,c", "0,0,nan"])
def test_malformed_start_exits_2_with_one_line(tmp_path, capsys, start):
    rc = main([*BASE, "--start", start, "--goal", "0,3,0", "--out", str(tmp_path / "nav")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--start" in err[0]


def test_failed_run_exits_4_and_still_writes_the_summary(tmp_path, capsys):
    """A steering module stuck across the path trips the steering watchdog: the run stops
    early, which is a failed navigation whatever the tracker's accuracy."""
    cfg = tmp_path / "stuck.toml"
    cfg.write_text("[faults.stuck_module]\nmodule = 0\nangle = 1.5\nstart = 0.5\n")
    out = tmp_path / "nav"
    rc = main(["navigate", "--map", "paper", "--plant", "actuated", "--config", str(cfg),
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 4
    assert err[-1].startswith("triswerve navigate: run failed:")
    s = json.loads((out / "summary.json").read_text())
    assert s["healthy"] is False and s["tracking"]["completed"] is False


def test_navigate_dt_runs_at_that_period(tmp_path, capsys):
    out = tmp_path / "nav"
    rc = main([*BASE, "--start", "0,0,0", "--goal", "0,3,0", "--dt", "0.02",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert s["tracking"]["dt_s"] == 0.02
    with open(out / "log.csv", newline="") as f:
        t = [float(r["t"]) for r in csv.DictReader(f)]
    assert all(abs((b - a) - 0.02) < 1e-9 for a, b in itertools.pairwise(t))
