"""Path geometry: arc length, curvature (local circle fit), smoothing, spline fit."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from triswerve.errors import TrajectoryError
from triswerve.reference import arc_length, curvature, fit_path, resample_uniform, smooth_points


def _circle(r, n, start, sweep, rng=None, uneven=False):
    if uneven:
        a = np.sort(rng.uniform(0.0, 1.0, n))
        a = (a - a[0]) / (a[-1] - a[0])
    else:
        a = np.linspace(0.0, 1.0, n)
    ang = start + sweep * a
    return r * np.column_stack([np.cos(ang), np.sin(ang)]) + np.array([0.3, -1.2])


@settings(max_examples=80, deadline=None)
@given(
    r=st.floats(0.05, 20.0),
    n=st.integers(5, 400),
    start=st.floats(-np.pi, np.pi),
    sweep=st.floats(0.5, 2.0 * np.pi - 0.1),
    ccw=st.booleans(),
    uneven=st.booleans(),
    seed=st.integers(0, 2**31 - 1),
)
def test_circle_curvature_is_one_over_r(r, n, start, sweep, ccw, uneven, seed):
    """Sampled circles of any radius, density, start and spacing: kappa = +-1/r to 1e-3.

    Samples more than half a turn apart are excluded: from the points alone, such a gap
    is the shorter arc the other way round (the turn direction is then ambiguous; CI
    drew 5 uneven samples over 344 degrees).
    """
    rng = np.random.default_rng(seed)
    xy = _circle(r, n, start, sweep if ccw else -sweep, rng, uneven)
    # The same draw as _circle's: the angular steps between consecutive samples.
    a = np.sort(np.random.default_rng(seed).uniform(0.0, 1.0, n)) if uneven else \
        np.linspace(0.0, 1.0, n)
    assume(sweep * np.max(np.diff(a)) / (a[-1] - a[0]) < 0.9 * np.pi)
    k = curvature(xy)
    sign = 1.0 if ccw else -1.0
    # The circle fit is exact, ends included; 1e-3 is the brief's tolerance.
    np.testing.assert_allclose(k * r * sign, 1.0, rtol=1e-3)


def test_straight_line_has_zero_curvature_even_unevenly_sampled():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 5, 50))
    xy = np.column_stack([1.0 + 0.6 * t, -2.0 + 0.8 * t])
    assert np.max(np.abs(curvature(xy))) < 1e-9


def test_noisy_circle_curvature_with_window():
    """1 mm noise on points every ~1 cm (r = 1 m): a 0.5 m window gives kappa within 3 %
    everywhere and 1 % RMS, where the 3-point fit is off by more than 100 %."""
    rng = np.random.default_rng(1)
    n = 560
    a = np.sort(rng.uniform(0.0, 0.9 * 2 * np.pi, n))
    xy = np.column_stack([np.cos(a), np.sin(a)]) + rng.normal(0.0, 1e-3, (n, 2))
    raw = curvature(xy)
    assert np.max(np.abs(raw - 1.0)) > 1.0
    k = curvature(xy, window=0.5)
    assert np.max(np.abs(k - 1.0)) < 0.03
    assert np.sqrt(np.mean((k - 1.0) ** 2)) < 0.01
    sm = smooth_points(xy, 0.5)
    before = np.sqrt(np.mean((np.hypot(*xy.T) - 1.0) ** 2))
    after = np.sqrt(np.mean((np.hypot(*sm.T) - 1.0) ** 2))
    assert after < 0.4 * before


def test_smoothing_keeps_a_clean_circle_and_thins_it():
    xy = _circle(0.7, 200, 0.2, 4.0)
    sm = smooth_points(xy, 0.3)
    np.testing.assert_allclose(np.hypot(sm[:, 0] - 0.3, sm[:, 1] + 1.2), 0.7, atol=1e-9)
    np.testing.assert_allclose(sm[[0, -1]], xy[[0, -1]], atol=1e-9)
    assert np.min(np.hypot(*np.diff(sm, axis=0).T)[:-1]) >= 0.15 * 0.99


def test_noisy_path_trajectory_with_smoothing_matches_the_clean_one():
    """700 points of a 1 m circle, uneven, 1 mm noise: raw, the points zigzag (the fit
    sees cusps); smoothed over 0.3 m, curvature within 8 % and the duration within 2 %
    of the clean circle's."""
    from triswerve.reference import trajectory_from_path
    from triswerve.robot.params import RobotParams

    robot = RobotParams.paper()
    rng = np.random.default_rng(0)
    a = np.sort(rng.uniform(0, 2 * np.pi, 700))
    a[0], a[-1] = 0.0, 2 * np.pi
    clean = np.column_stack([np.sin(a), 1 - np.cos(a)])
    noisy = clean + rng.normal(0, 1e-3, clean.shape)
    with pytest.raises(TrajectoryError, match="cusp"):
        trajectory_from_path(robot, noisy)
    ref = trajectory_from_path(robot, clean)
    traj = trajectory_from_path(robot, noisy, smoothing=0.3)
    assert np.max(np.abs(traj.kappa[20:-20] - 1.0)) < 0.08
    assert traj.duration == pytest.approx(ref.duration, rel=0.02)


def test_repeated_points_get_the_previous_curvature():
    xy = _circle(2.0, 50, 0.0, 3.0)
    xy = np.insert(xy, 10, xy[10], axis=0)
    k = curvature(xy)
    assert k.shape == (51,)
    np.testing.assert_allclose(k, 0.5, rtol=1e-6)


def test_arc_length_and_fit_path_length():
    xy = _circle(1.5, 2001, 0.0, 2 * np.pi)
    assert arc_length(xy)[-1] == pytest.approx(3 * np.pi, rel=1e-6)
    g = fit_path(xy)
    assert g.length == pytest.approx(3 * np.pi, rel=1e-10)
    s = np.linspace(0, g.length, 500)
    # Interpolating cubic through 2001 points: 1.4e-5 at the (Bessel) ends.
    np.testing.assert_allclose(g.curvature(s), 1 / 1.5, rtol=3e-5)
    # Tangent is continuous (unwrapped) over the full lap.
    phi = g.tangent_angle(s)
    assert phi[-1] - phi[0] == pytest.approx(2 * np.pi, rel=1e-8)


def test_resample_uniform_spacing():
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0, 3, 40))
    g = fit_path(np.column_stack([t, np.sin(t)]))
    s, xy = resample_uniform(g, 0.01)
    assert np.ptp(np.diff(s)) < 1e-12 and np.diff(s)[0] <= 0.01
    chords = np.hypot(*np.diff(xy, axis=0).T)
    # Chords of a smooth curve at 1 cm are within kappa^2 ds^2 / 24 of the arc.
    np.testing.assert_allclose(chords, np.diff(s), rtol=1e-5)


def test_fit_path_rejects_bad_points():
    with pytest.raises(TrajectoryError, match="at least 2 distinct"):
        fit_path(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(TrajectoryError, match="not finite"):
        fit_path(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    with pytest.raises(TrajectoryError, match="one heading per point"):
        fit_path(np.array([[0.0, 0.0], [1.0, 1.0]]), np.zeros(3))
