"""Dense clearance of a pose path: the Lipschitz culling never misses the minimum."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_dense_collision_free, dense_min_clearance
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


def _length(p: np.ndarray) -> float:
    return float(np.hypot(*np.diff(p[:, :2], axis=0).T).sum())


@pytest.fixture(scope="module")
def paper_raw():
    from triswerve.planning.planner import FootprintPlanner

    planner = FootprintPlanner(PAPER, ROBOT)
    s, g = np.array(PAPER.start), np.array(PAPER.goal)
    raw = planner._lattice_raw(s, g, planner.lattice_config)
    raw[:, 2] = np.unwrap(raw[:, 2])
    return raw


def test_shortcut_and_tighten_keep_each_segments_margin(paper_raw):
    from triswerve.planning.smoothing import shortcut_with_margins, tighten

    short, margins = shortcut_with_margins(paper_raw, CHECKER, 0.12)
    assert len(margins) == len(short) - 1 and np.all(margins <= 0.12)
    # The shortcut keeps raw poses, in order.
    idx = [int(np.flatnonzero(np.all(paper_raw == q, axis=1))[0]) for q in short]
    assert idx == sorted(idx) and idx[0] == 0 and idx[-1] == len(paper_raw) - 1
    taut = tighten(short, CHECKER, np.minimum(margins, 0.02), sweeps=4)
    assert _length(taut) < _length(short) - 0.1  # on paper: 20.39 m -> about 20.0 m
    np.testing.assert_array_equal(taut[[0, -1]], short[[0, -1]])
    # Independent check: the exact clearance along every segment, densely sampled, is at
    # least that segment's margin (the split segments inherit their parent's).
    d = np.hypot(*np.diff(short[:, :2], axis=0).T)
    seg_m = np.concatenate([[m, m] if dd > 0.6 else [m] for m, dd in
                            zip(np.minimum(margins, 0.02), d, strict=True)])
    assert len(seg_m) == len(taut) - 1
    for a, b, m in zip(taut[:-1], taut[1:], seg_m, strict=True):
        assert dense_min_clearance(PAPER, ROBOT.footprint, np.array([a, b])) >= m - 1e-9


def test_tightened_plan_is_verified_and_shorter():
    from triswerve.planning.planner import FootprintPlanner
    from triswerve.planning.smoothing import SmoothingConfig

    s, g = np.array(PAPER.start), np.array(PAPER.goal)
    plain = FootprintPlanner(PAPER, ROBOT).plan(s, g)
    taut = FootprintPlanner(PAPER, ROBOT, smoothing=SmoothingConfig(tighten_sweeps=4)).plan(s, g)
    assert taut.length_m < plain.length_m - 0.1
    assert assert_dense_collision_free(PAPER, ROBOT.footprint, taut.poses) >= 0.005 - 1e-9
    assert dense_min_clearance(PAPER, ROBOT.footprint, taut.poses) >= taut.min_clearance_m - 1e-9
    assert taut.min_clearance_m >= 0.005 - 1e-9


@pytest.mark.parametrize("kw", [{"tighten_sweeps": -1}, {"tighten_sweeps": 1.5},
                                {"tighten_margin": -0.01}, {"tighten_margin": float("nan")}])
def test_smoothing_config_rejects_bad_tightening(kw):
    from triswerve.planning.smoothing import SmoothingConfig

    with pytest.raises(ValueError, match=r"SmoothingConfig\.tighten"):
        SmoothingConfig(**kw)
