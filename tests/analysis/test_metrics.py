"""Tracking metrics: signed lateral error, heading wrap, along-track, summary numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.analysis.metrics import RELOCATE_M, compute_metrics, path_errors, summary_dict
from triswerve.geometry import se2_log_step
from triswerve.reference.trajectory import Trajectory


def traj_from_states(states, dt=0.01) -> Trajectory:
    states = np.asarray(states, dtype=float)
    controls = np.zeros_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(states[:, :2], axis=0).T))])
    t = np.arange(len(states)) * dt
    return Trajectory(t=t, states=states, controls=controls, kappa=np.zeros(len(t)), s=s, dt=dt)


def straight(phi: float, length: float = 4.0, n: int = 401, x0=(0.3, -0.2)) -> Trajectory:
    r = np.linspace(0.0, length, n)
    st_ = np.stack([x0[0] + r * math.cos(phi), x0[1] + r * math.sin(phi), np.full(n, phi)], 1)
    return traj_from_states(st_)


def arc() -> Trajectory:
    """Three quarters of a circle of radius 2 m, counter-clockwise, 1200 samples."""
    a = np.linspace(0.0, 1.5 * math.pi, 1200)
    return traj_from_states(np.stack([2 * np.sin(a), 2 * (1 - np.cos(a)), a], 1))


def arc_length(ref: Trajectory) -> np.ndarray:
    """Arc length of every reference sample along its polyline [m]."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ref.states[:, :2], axis=0).T))])


def on_path(ref: Trajectory, s, lateral: float = 0.0) -> np.ndarray:
    """Poses ON the reference polyline at arc lengths s (linear between vertices, the
    first/last segment extended beyond the ends), moved ``lateral`` to the left of
    their segment, with the path's heading there."""
    s = np.asarray(s, dtype=float)
    ss, st_ = arc_length(ref), ref.states
    j = np.clip(np.searchsorted(ss, s, side="right") - 1, 0, len(ss) - 2)
    f = (s - ss[j]) / (ss[j + 1] - ss[j])
    p = st_[j] + f[:, None] * (st_[j + 1] - st_[j])
    d = st_[j + 1, :2] - st_[j, :2]
    left = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(*d.T)[:, None]
    p[:, :2] += lateral * left
    return p


@settings(max_examples=100, deadline=None)
@given(phi=st.floats(-math.pi, math.pi), d=st.floats(-0.5, 0.5),
       frac=st.floats(0.0, 1.0), dth=st.floats(-3.0, 3.0))
def test_straight_path_lateral_is_signed_offset(phi, d, frac, dth):
    ref = straight(phi)
    k = round(frac * (len(ref) - 1))
    base = ref.states[k]
    left = np.array([-math.sin(phi), math.cos(phi)])
    pose = np.array([*(base[:2] + d * left), phi + dth])
    e = path_errors(ref.t[k:k + 1], pose[None], ref)
    assert e.lateral[0] == pytest.approx(d, abs=1e-9)
    assert e.heading[0] == pytest.approx(dth, abs=1e-9)
    assert e.along_track[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("d", [0.05, -0.05, 0.2])
def test_circle_lateral_left_positive(d):
    radius, n = 1.0, 2001
    a = np.linspace(0.0, 2 * math.pi, n)
    ref = traj_from_states(np.stack([radius * np.sin(a), radius * (1 - np.cos(a)), a], 1))
    # Between the vertices, not on them: projection onto segments, not nearest samples.
    b = a[:-1] + 0.37 * np.diff(a)
    r = radius - d  # a counter-clockwise circle has its centre on the left
    poses = np.stack([r * np.sin(b), radius - r * np.cos(b), b], 1)
    t = ref.t[:-1] + 0.37 * ref.dt
    e = path_errors(t, poses, ref)
    dphi = 2 * math.pi / (n - 1)
    sagitta = radius * (1 - math.cos(dphi / 2))  # chord vs arc: the polyline's own error
    np.testing.assert_allclose(e.lateral, d, atol=sagitta + 1e-12)
    # The reference heading is interpolated linearly along each chord: within dphi / 10.
    np.testing.assert_allclose(e.heading, 0.0, atol=dphi / 10)


def test_heading_error_wraps():
    ref = straight(math.pi - 0.01)
    pose = np.array([[*ref.states[10, :2], -math.pi + 0.01]])
    assert path_errors(ref.t[10:11], pose, ref).heading[0] == pytest.approx(0.02, abs=1e-12)
    # Continuous (unwrapped) headings many turns apart are the same heading.
    ref2 = traj_from_states(ref.states + np.array([0.0, 0.0, 4 * math.pi]))
    pose2 = np.array([[*ref.states[10, :2], math.pi - 0.01]])
    assert path_errors(ref.t[10:11], pose2, ref2).heading[0] == pytest.approx(0.0, abs=1e-12)


def test_along_track_is_ahead_positive_and_ends_extend_as_rays():
    ref = straight(0.0, length=4.0, n=401, x0=(0.0, 0.0))
    poses = ref.states[:300].copy()
    poses[:, 0] += 0.1
    e = path_errors(ref.t[:300], poses, ref)
    np.testing.assert_allclose(e.along_track, 0.1, atol=1e-12)
    np.testing.assert_allclose(e.lateral, 0.0, atol=1e-12)
    # Behind the start, 3 cm to the right: lateral -0.03, not the distance to the start.
    e = path_errors([0.0], [[-0.2, -0.03, 0.0]], ref)
    assert e.lateral[0] == pytest.approx(-0.03) and e.along_track[0] == pytest.approx(-0.2)


def test_self_crossing_path_uses_the_current_pass():
    # Figure-eight: the path crosses itself at the origin with headings +-45 degrees.
    t = np.linspace(0, 2 * math.pi, 2001)
    x, y = np.sin(t), np.sin(t) * np.cos(t)
    th = np.unwrap(np.arctan2(np.cos(2 * t), np.cos(t)))
    ref = traj_from_states(np.stack([x, y, th], 1))
    k = 1000  # second pass through the origin, heading 3 pi / 4 (first pass: pi / 4)
    # 1 cm from the crossing along the first pass's line: on the first pass, 1 cm to the
    # side of the second.
    pose = (ref.states[k] + [0.01 / math.sqrt(2), 0.01 / math.sqrt(2), 0.0])[None]
    e = path_errors(ref.t[k:k + 1], pose, ref)
    assert abs(e.lateral[0]) == pytest.approx(0.01, abs=1e-4)
    assert abs(e.heading[0]) < 1e-3
    # A pure whole-path search (window=inf; window=None was that before the continuous
    # search became the default) snaps to the first pass: heading "error" of 90 degrees.
    e_all = path_errors(ref.t[k:k + 1], pose, ref, window=math.inf)
    assert abs(e_all.lateral[0]) < 1e-4
    assert abs(e_all.heading[0]) == pytest.approx(math.pi / 2, abs=1e-2)


def test_summary_numbers_on_synthetic_errors():
    ref = straight(0.0, length=4.0, n=401, x0=(0.0, 0.0))
    offs = np.array([0.01, -0.03, 0.02, 0.0] * 100 + [0.0])
    poses = ref.states.copy()
    poses[:, 1] += offs
    poses[:, 2] += np.radians(np.tile([1.0, -2.0], 201)[:401])
    m = compute_metrics(ref.t, poses, ref, compute_us=np.arange(1, 402, dtype=float),
                        horizons=np.tile([5, 15], 201)[:401],
                        statuses=["optimal"] * 399 + ["fallback_shifted", "fallback_stop"])
    assert m.lateral_error_max_m == pytest.approx(0.03, abs=1e-12)
    assert m.lateral_error_rmse_m == pytest.approx(math.sqrt(np.mean(offs**2)), rel=1e-9)
    assert m.heading_error_max_deg == pytest.approx(2.0, rel=1e-9)
    h = np.tile([1.0, -2.0], 201)[:401]
    assert m.heading_error_rmse_deg == pytest.approx(math.sqrt(np.mean(h**2)), rel=1e-9)
    assert m.solve_time_median_us == 201.0
    assert m.solve_time_p99_us == pytest.approx(np.percentile(np.arange(1, 402), 99))
    assert m.solve_time_max_us == 401.0
    assert (m.horizon_min, m.horizon_max) == (5, 15)
    assert m.horizon_mean == pytest.approx((201 * 5 + 200 * 15) / 401)
    assert m.solver_failures == 2 and m.steps == 401
    d = summary_dict(m, controller="dmpc")
    assert next(iter(d)) == "controller" and d["lateral_error_max_m"] == m.lateral_error_max_m


def test_all_searches_agree_on_a_simple_path_without_lag():
    # Where the path does not come back near itself and the robot keeps up, the
    # continuous (default), time-windowed and whole-path searches find the same points.
    ref = arc()
    rng = np.random.default_rng(1)
    poses = ref.states + rng.normal(0.0, [0.02, 0.02, 0.05], ref.states.shape)
    e = path_errors(ref.t, poses, ref)
    for window in (1.0, math.inf):
        g = path_errors(ref.t, poses, ref, window=window)
        for name in ("lateral", "heading", "along_track", "s_nearest"):
            np.testing.assert_array_equal(getattr(e, name), getattr(g, name))


def test_metrics_of_a_recorded_pose_log_match_the_run(tmp_path):
    from triswerve.analysis.metrics import metrics_from_log
    from triswerve.analysis.pose_log import load_pose_log
    from triswerve.sim.runlog import RunLog

    a = np.linspace(0.0, math.pi, 400)
    ref = traj_from_states(np.stack([np.sin(a), 1 - np.cos(a), a], 1))
    n = len(ref)
    true = ref.states + np.array([0.003, -0.002, 0.01]) * np.sin(5 * a)[:, None]
    z = np.zeros((n, 3))
    log = RunLog(t=ref.t, true_pose=true, meas_pose=true, pose_valid=np.ones(n),
                 ref_pose=ref.states, ref_twist=ref.controls, kappa_ref=ref.kappa,
                 cmd_twist=z, true_twist=z, set_speed=z, set_angle=z, act_speed=z,
                 act_angle=z, fk_residual=np.zeros(n), horizon=np.full(n, 5),
                 control_horizon=np.full(n, 5), compute_us=np.full(n, 10.0),
                 call_us=np.full(n, 12.0), status=["optimal"] * n)
    log.to_csv(tmp_path / "log.csv")
    rec = load_pose_log(tmp_path / "log.csv")  # a run's log.csv is a valid pose log
    m_log = compute_metrics(rec.t, rec.poses, ref)
    m_run = metrics_from_log(log, ref)
    assert m_log.lateral_error_max_m == m_run.lateral_error_max_m
    assert m_log.heading_error_rmse_deg == m_run.heading_error_rmse_deg
    assert m_log.along_track_error_rmse_m == m_run.along_track_error_rmse_m


# --- Lag, late logs and crossings: the continuous nearest-point search -------------


@pytest.fixture(scope="module")
def eight() -> Trajectory:
    from triswerve.reference import load_trajectory
    from triswerve.robot.params import RobotParams

    return load_trajectory("figure-eight", RobotParams.paper())


@pytest.mark.parametrize("lag", [0.5, 2.0, 3.0])
@pytest.mark.parametrize("shape", ["straight", "arc"])
def test_lag_is_along_track_error_not_lateral(shape, lag):
    ref = straight(0.3, length=8.0, n=801) if shape == "straight" else arc()
    ss = arc_length(ref)
    # The robot is `lag` behind the time-indexed reference point all along (behind the
    # start on the straight's backward ray at first; from the start on, on the arc).
    k = slice(None) if shape == "straight" else ss >= lag
    poses = on_path(ref, ss[k] - lag)
    e = path_errors(ref.t[k], poses, ref)
    np.testing.assert_allclose(e.lateral, 0.0, atol=1e-9)
    np.testing.assert_allclose(e.heading, 0.0, atol=1e-9)
    np.testing.assert_allclose(e.along_track, -lag, atol=1e-9)
    np.testing.assert_allclose(e.s_nearest, ss[k] - lag, atol=1e-9)
    if lag > 1.0:  # the old 1 m time window read the lag as metres of lateral error
        old = path_errors(ref.t[k], poses, ref, window=1.0)
        assert np.max(np.abs(old.lateral)) > 0.5 * (lag - 1.0)


@pytest.mark.parametrize("d", [0.1, -0.1])
def test_lagging_robot_offset_left_is_positive_lateral(d):
    ref = straight(-1.1, length=8.0, n=801)
    ss = arc_length(ref)
    e = path_errors(ref.t, on_path(ref, ss - 2.0, d), ref)
    np.testing.assert_allclose(e.lateral, d, atol=1e-9)
    np.testing.assert_allclose(e.along_track, -2.0, atol=1e-9)
    # On a curve the polyline's chords bend away by at most their sagitta (here 7 µm).
    ref = arc()
    ss = arc_length(ref)
    k = ss >= 2.0
    e = path_errors(ref.t[k], on_path(ref, ss[k] - 2.0, d), ref)
    np.testing.assert_allclose(e.lateral, d, atol=1e-5)
    np.testing.assert_allclose(e.along_track, -2.0, atol=1e-5)


def test_log_starting_2s_late_measures_lateral_and_reads_ahead():
    from triswerve.analysis.evaluate import evaluate_log
    from triswerve.analysis.pose_log import PoseLog

    ref = arc()
    ss = arc_length(ref)
    k0 = 200  # the log starts 2 s into the run, but its first sample is taken as t = 0
    poses = on_path(ref, ss[k0:], 0.02)
    t_log = ref.t[k0:] - ref.t[k0]
    e = path_errors(t_log, poses, ref)
    np.testing.assert_allclose(e.lateral, 0.02, atol=1e-5)
    # Poses at the vertices moved 2 cm inward project onto the previous chord, d x the
    # chord's turn (4 mrad) = 8e-5 m back along the path.
    np.testing.assert_allclose(e.s_nearest, ss[k0:], atol=1e-4)
    ahead = ss[k0:] - np.interp(t_log, ref.t, ss)  # 2 s worth of arc length
    np.testing.assert_allclose(e.along_track, ahead, atol=1e-4)
    assert np.min(e.along_track) > 0.5
    log = PoseLog(t=t_log + 100.0, poses=poses, source="late.csv", duplicates_dropped=0,
                  reordered=False, gaps=(), median_dt=ref.dt)
    m = evaluate_log(log, ref).metrics
    assert m.lateral_error_max_m == pytest.approx(0.02, abs=1e-5)
    assert m.along_track_error_rmse_m == pytest.approx(math.sqrt(np.mean(ahead**2)), abs=1e-4)


@pytest.mark.parametrize("lag", [0.5, 3.0])
def test_figure_eight_crossing_keeps_the_pass(eight, lag):
    ss = arc_length(eight)
    total = ss[-1]
    # The robot drives the whole lap `lag` behind the reference, whose clock runs on
    # past its end (where the time-indexed point stays at the end).
    s_robot = ss
    s_ref = s_robot + lag
    t = np.where(s_ref <= total, np.interp(s_ref, ss, eight.t), eight.t[-1] + s_ref - total)
    poses = on_path(eight, s_robot, 0.03)
    e = path_errors(t, poses, eight)
    # Continuity: the nearest point moves with the robot, no jump to the other pass.
    assert np.max(np.abs(np.diff(e.s_nearest))) < 0.05
    np.testing.assert_allclose(e.s_nearest, s_robot, atol=0.01)
    np.testing.assert_allclose(e.lateral, 0.03, atol=2e-3)
    np.testing.assert_allclose(e.along_track, s_robot - np.minimum(s_ref, total), atol=0.01)
    # At the crossing on the second pass the robot is 3 cm from the first pass's line
    # along its own: it stays on the second pass.
    i = int(np.argmin(np.abs(s_robot - total / 2)))
    assert np.hypot(*poses[i, :2]) < 0.05
    assert e.s_nearest[i] == pytest.approx(total / 2, abs=0.02)
    # The whole-path search without continuity jumps passes there.
    g = path_errors(t, poses, eight, window=math.inf)
    assert np.max(np.abs(np.diff(g.s_nearest))) > 1.0


def test_figure_eight_start_at_the_crossing(eight):
    ss = arc_length(eight)
    total = ss[-1]
    # A run with an initial offset at the crossing starts on the first pass (the clock
    # says so), though the offset points along the second pass.
    pose = on_path(eight, [0.0], 0.05)
    pose[0, 2] += 0.1
    e = path_errors([0.0], pose, eight)
    assert e.s_nearest[0] == pytest.approx(0.0, abs=0.01)
    assert e.lateral[0] == pytest.approx(0.05, abs=1e-3)
    # A log that starts late, at the crossing on the second pass, with its first sample
    # taken as t = 0: the pose's heading picks the second pass.
    i = int(np.argmin(np.abs(ss - total / 2)))
    e = path_errors(eight.t[i:] - eight.t[i], on_path(eight, ss[i:], 0.05), eight)
    np.testing.assert_allclose(e.s_nearest, ss[i:], atol=0.01)
    np.testing.assert_allclose(e.lateral, 0.05, atol=2e-3)


def test_a_stray_pose_does_not_move_the_search(eight):
    ss = arc_length(eight)
    poses = on_path(eight, ss)
    poses[300, :2] += [0.0, 0.6]  # one glitch of the pose source, off the whole path
    e = path_errors(eight.t, poses, eight)
    ok = np.arange(len(ss)) != 300
    np.testing.assert_allclose(e.s_nearest[ok], ss[ok], atol=1e-9)
    np.testing.assert_allclose(e.lateral[ok], 0.0, atol=1e-9)
    assert abs(e.lateral[300]) > RELOCATE_M


def test_search_recovers_from_a_jump_of_the_log(eight):
    ss = arc_length(eight)
    # The pose source jumps 1.5 m along the path (a relocalised laser scan) and stays.
    s_robot = np.where(np.arange(len(ss)) < 200, ss, ss + 1.5)[:-150]
    e = path_errors(eight.t[:-150], on_path(eight, s_robot), eight)
    np.testing.assert_allclose(e.s_nearest, s_robot, atol=1e-9)
    np.testing.assert_allclose(e.lateral, 0.0, atol=1e-9)


def test_non_finite_poses_get_nan_and_are_skipped():
    ref = straight(0.0, x0=(0.0, 0.0))
    poses = ref.states.copy()
    poses[:, 1] += 0.01
    poses[50] = np.nan
    e = path_errors(ref.t, poses, ref)
    assert np.isnan(e.lateral[50]) and np.isnan(e.s_nearest[50])
    ok = np.arange(len(ref)) != 50
    np.testing.assert_allclose(e.lateral[ok], 0.01, atol=1e-12)
    with pytest.raises(ValueError, match="window"):
        path_errors(ref.t, poses, ref, window=0.0)


_REFS: dict[str, Trajectory] = {}


def _ref(name: str) -> Trajectory:
    if name not in _REFS:
        if name == "figure-eight":
            from triswerve.reference import load_trajectory
            from triswerve.robot.params import RobotParams

            _REFS[name] = load_trajectory(name, RobotParams.paper())
        else:
            _REFS[name] = straight(0.7, length=8.0, n=801) if name == "straight" else arc()
    return _REFS[name]


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(["straight", "arc", "figure-eight"]),
       seed=st.integers(0, 2**32 - 1), n=st.integers(40, 300),
       max_lag=st.floats(0.0, 3.0))
def test_poses_on_the_path_in_order_have_zero_lateral_error(name, seed, n, max_lag):
    ref = _ref(name)
    ss = arc_length(ref)
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, ref.t[-1], n))
    lag = rng.uniform(-max_lag, max_lag, n)  # random along-track lags, ahead or behind
    s = np.sort(np.clip(np.interp(t, ref.t, ss) - lag, 0.05, ss[-1] - 0.05))
    e = path_errors(t, on_path(ref, s), ref)
    np.testing.assert_allclose(e.lateral, 0.0, atol=1e-9)
    np.testing.assert_allclose(e.s_nearest, s, atol=1e-9)
    np.testing.assert_allclose(e.along_track, s - np.interp(t, ref.t, ss), atol=1e-9)
