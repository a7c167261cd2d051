"""The OMPL peer of the planning benchmark: same checker, a valid path, a named extra."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import dense_min_clearance

import triswerve.benchmarks.ompl_peer as peer
from triswerve.planning.maps import Map
from triswerve.robot.params import load_robot

ROBOT = load_robot("paper")


def test_ompl_plans_a_path_valid_for_the_same_checker():
    pytest.importorskip("ompl")
    m = Map("room", (0.0, 2.0, 0.0, 1.0), ())
    res = peer.plan_ompl(m, ROBOT.footprint, np.array([0.3, 0.5, 0.0]),
                         np.array([1.7, 0.5, 1.0]), planner="BITstar", time_s=0.3)
    assert res.solved
    np.testing.assert_allclose(res.poses[0], [0.3, 0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(res.poses[-1, :2], [1.7, 0.5], atol=1e-9)
    assert res.length_m >= 1.4 - 1e-9  # never shorter than the straight line
    assert dense_min_clearance(m, ROBOT.footprint, res.poses) >= 0.0


def test_missing_ompl_names_the_extra(monkeypatch):
    monkeypatch.setattr(peer, "ompl_modules", lambda: None)
    with pytest.raises(ImportError, match=r"triswerve\[bench\]"):
        peer.plan_ompl(Map("room", (0.0, 2.0, 0.0, 1.0), ()), ROBOT.footprint,
                       np.zeros(3), np.ones(3))
