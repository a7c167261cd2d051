"""Loading a path CSV reports its stages (a million-point path takes tens of seconds)."""

from __future__ import annotations

import numpy as np

from triswerve.reference import load_trajectory
from triswerve.robot.params import RobotParams


def test_a_path_csv_reports_read_fit_profile_and_sampling(tmp_path) -> None:
    s = np.linspace(0.0, 3.0, 301)
    path = tmp_path / "p.csv"
    np.savetxt(path, np.c_[s, 0.3 * np.sin(s)], delimiter=",", header="x,y", comments="")
    calls: list[tuple[int, int, str]] = []
    traj = load_trajectory(str(path), RobotParams.paper(),
                           progress=lambda d, t, w: calls.append((d, t, w)))
    assert [c[:2] for c in calls] == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert calls[0][2] == "301 rows read" and len(traj) > 1
