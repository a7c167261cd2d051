"""Choreo .traj import: the sample file holds a rest-to-rest quintic move (x, y and
heading), sampled every 0.1 s in Choreo's 2025 schema, so the exact motion is known."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from triswerve.cli import main
from triswerve.errors import TrajectoryError
from triswerve.geometry import world_to_body
from triswerve.reference import load_trajectory
from triswerve.reference.choreo import read_choreo
from triswerve.robot.params import load_robot

SAMPLE = Path(__file__).parent / "data" / "choreo_move.traj"
T = 3.0
P0, P1 = np.array([1.0, 1.0, 0.0]), np.array([2.2, 1.6, 1.0])


def _exact(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = t / T
    f = 10 * s**3 - 15 * s**4 + 6 * s**5
    df = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    return P0 + f[:, None] * (P1 - P0), df[:, None] * (P1 - P0)


def test_choreo_move_matches_the_motion() -> None:
    traj = load_trajectory(str(SAMPLE), load_robot("paper"), dt=0.01)
    assert traj.duration == pytest.approx(T)
    pose, _ = _exact(traj.t)
    # Hermite segments through exact poses and velocities: error O(h^4) for h = 0.1 s.
    assert np.max(np.abs(traj.states - pose)) < 1e-5
    # Body twists: the field-relative velocity turned into {B}; the discrete control is
    # the average over a period, compared at the period's middle.
    mid_pose, mid_rate = _exact(traj.t[:-1] + 0.005)
    body = world_to_body(mid_pose[:, 2], mid_rate)
    assert np.max(np.abs(traj.controls[:-1] - body)) < 1e-4
    t, poses, rates = read_choreo(SAMPLE)
    assert np.allclose(poses[[0, -1]], [P0, P1])
    assert len(t) == 31 and np.allclose(rates[[0, -1]], 0.0)


def test_choreo_over_the_limits_is_refused(tmp_path: Path) -> None:
    doc = json.loads(SAMPLE.read_text())
    for s in doc["trajectory"]["samples"]:  # the same move 4x faster
        s["t"] /= 4.0
        for k in ("vx", "vy", "omega"):
            s[k] *= 4.0
    fast = tmp_path / "fast.traj"
    fast.write_text(json.dumps(doc))
    with pytest.raises(TrajectoryError, match=r"fast.traj: exceeds robot 'paper''s limits "
                                              r"\(.*body_accel \d+\.\d\dx"):
        load_trajectory(str(fast), load_robot("paper"))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["trajectory"]["samples"][3].pop("vx"), r"sample 3: field 'vx'"),
    (lambda d: d["trajectory"]["samples"][5].update(t=0.0), r"sample 5: time 0 s does not"),
    (lambda d: d["trajectory"].update(sampleType="Differential"), r"sampleType is Differ"),
    (lambda d: d.pop("trajectory"), r"no samples; expected a Choreo .traj"),
])
def test_bad_choreo_names_the_problem(tmp_path: Path, edit, message: str) -> None:
    doc = json.loads(SAMPLE.read_text())
    edit(doc)
    bad = tmp_path / "bad.traj"
    bad.write_text(json.dumps(doc))
    with pytest.raises(TrajectoryError, match=message):
        read_choreo(bad)


def test_choreo_2024_format(tmp_path: Path) -> None:
    doc = json.loads(SAMPLE.read_text())
    names = {"t": "timestamp", "vx": "velocityX", "vy": "velocityY", "omega": "angularVelocity"}
    old = {"samples": [{names.get(k, k): v for k, v in s.items()}
                       for s in doc["trajectory"]["samples"]]}
    path = tmp_path / "old.traj"
    path.write_text(json.dumps(old))
    assert all(np.array_equal(a, b) for a, b in zip(read_choreo(path), read_choreo(SAMPLE),
                                                     strict=True))


def test_track_a_choreo_trajectory(tmp_path: Path) -> None:
    assert main(["track", "--trajectory", str(SAMPLE), "--plant", "kinematic",
                 "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["lateral_error_max_m"] < 0.01
