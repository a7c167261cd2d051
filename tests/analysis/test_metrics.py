"""Tracking metrics: signed lateral error, heading wrap, along-track, summary numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.analysis.metrics import compute_metrics, path_errors, summary_dict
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
    # A global search snaps to the first pass: heading "error" of 90 degrees.
    e_all = path_errors(ref.t[k:k + 1], pose, ref, window=None)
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


def test_windowed_search_equals_global_search_on_a_simple_path():
    # Where the path does not come back near itself, the window only saves time.
    a = np.linspace(0.0, 1.5 * math.pi, 1200)
    ref = traj_from_states(np.stack([2 * np.sin(a), 2 * (1 - np.cos(a)), a], 1))
    rng = np.random.default_rng(1)
    poses = ref.states + rng.normal(0.0, [0.02, 0.02, 0.05], ref.states.shape)
    e, g = path_errors(ref.t, poses, ref), path_errors(ref.t, poses, ref, window=None)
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
