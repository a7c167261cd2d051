"""Work bounded by the input's size: blocked fits equal one-shot fits, dense points are
pre-averaged without changing the smoothed path, and oversized inputs are refused."""

import importlib

import numpy as np
import pytest

from triswerve.errors import TrajectoryError
from triswerve.reference import builtin_trajectory, load_trajectory, trajectory_from_path
from triswerve.reference.path import curvature, fit_path
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams

PAPER = RobotParams.paper()
# The package re-exports functions of the same names: take the modules themselves.
path_mod = importlib.import_module("triswerve.reference.path")
profile_mod = importlib.import_module("triswerve.reference.speed_profile")


def _noisy_circle(n: int, r: float = 2.0, sigma: float = 1e-4, seed: int = 0) -> np.ndarray:
    t = np.linspace(0.0, 1.5 * np.pi, n)
    rng = np.random.default_rng(seed)
    return np.column_stack([r * np.cos(t), r * np.sin(t)]) + rng.normal(0, sigma, (n, 2))


def test_blocked_circle_fit_equals_one_block(monkeypatch):
    xy = _noisy_circle(3000)
    whole = curvature(xy, window=0.05)
    monkeypatch.setattr(path_mod, "_FIT_BLOCK", 500)  # many blocks of a few points
    assert np.array_equal(curvature(xy, window=0.05), whole)


def test_blocked_interval_cap_equals_one_block(monkeypatch):
    whole = builtin_trajectory("figure-eight", PAPER)
    monkeypatch.setattr(profile_mod, "_CHUNK", 7)
    blocked = builtin_trajectory("figure-eight", PAPER)
    assert np.array_equal(blocked.states, whole.states)


def test_dense_points_are_pre_averaged_and_keep_the_circle():
    # 200 000 points 24 um apart, rounded to 1 um: a window of 5 cm spans ~4000 points,
    # pre-averaged down to ~32; the smoothed path keeps the circle's curvature.
    xy = np.round(_noisy_circle(200_000, sigma=0.0), 6)
    geometry = fit_path(xy, smoothing=0.05)
    k = geometry.curvature(np.linspace(0.2, geometry.length - 0.2, 500))
    assert np.max(np.abs(k - 0.5)) < 0.02


@pytest.mark.parametrize("scale, hint", [(1e5, "metres"), (1.0, None)])
def test_huge_path_is_refused_before_allocating(scale, hint):
    xy = scale * np.column_stack([np.linspace(0, 20, 50), np.zeros(50)])
    if hint is None:
        assert isinstance(trajectory_from_path(PAPER, xy), Trajectory)
        return
    with pytest.raises(TrajectoryError, match=r"grid nodes.*limit of 2,000,000.*metres"):
        trajectory_from_path(PAPER, xy)


def test_tiny_limit_is_refused_by_sample_count():
    slow = PAPER.with_limits(max_yaw_rate=1e-9)
    with pytest.raises(TrajectoryError, match=r"samples at dt = 0.01 s.*limit of 2,000,000"):
        builtin_trajectory("circle", slow)


def test_timed_csv_with_a_curvature_window_keeps_one_curvature_per_sample(tmp_path):
    # Smoothing thins points; the curvature of a time-stamped file's samples used to be
    # indexed through the thinned spline (IndexError).  A 1 m circle at 0.3 m/s.
    t = np.arange(0.0, 6.0, 0.01)
    f = tmp_path / "timed.csv"
    rows = "".join(f"{ti:.2f},{np.sin(0.3 * ti):.9f},{1 - np.cos(0.3 * ti):.9f},{0.3 * ti:.9f}\n"
                   for ti in t)
    f.write_text("t,x,y,theta\n" + rows)
    traj = load_trajectory(str(f), PAPER, smoothing=0.05)
    assert len(traj.kappa) == len(traj) and np.allclose(traj.kappa[20:-20], 1.0, atol=0.01)
