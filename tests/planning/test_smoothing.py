"""Dense clearance of a pose path: the Lipschitz culling never misses the minimum."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import dense_min_clearance
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.planning.collision import CollisionChecker
from triswerve.planning.maps import load_map
from triswerve.planning.smoothing import path_min_clearance
from triswerve.robot.params import load_robot

ROBOT = load_robot("paper")
PAPER = load_map("paper")
CHECKER = CollisionChecker(PAPER, ROBOT.footprint)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_path_min_clearance_equals_uncull_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    # A random walk along lane 1 (y in [-0.35, 0.35]) with steps of up to 4 cm / 6 degrees.
    n = 30
    steps = np.column_stack([rng.uniform(0.0, 0.04, n), rng.uniform(-0.02, 0.02, n),
                             rng.uniform(-0.1, 0.1, n)])
    poses = np.array([-1.0, rng.uniform(-0.1, 0.1), rng.uniform(-np.pi, np.pi)]) + np.vstack(
        [np.zeros(3), np.cumsum(steps, axis=0)])
    got = path_min_clearance(CHECKER, poses, CHECKER.clearance(poses))
    want = dense_min_clearance(PAPER, ROBOT.footprint, poses)
    assert got == pytest.approx(want, abs=1e-12)
