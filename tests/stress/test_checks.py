"""The stress checker: synthetic violations are caught, a clean run passes, and the
tracker's own bookkeeping (guard, active, status) plays no part."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from stress_helpers import edited, straight_run

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.stress.checks import CHECKS, LIMIT_CHECKS, CheckSettings, check_run
from triswerve.stress.measures import path_errors

PARAMS = RobotParams.paper()


@pytest.fixture(scope="module")
def clean():
    return straight_run(PARAMS)


def verdict(log, **kw):
    return check_run(log, PARAMS, reference_steps=kw.pop("reference_steps", len(log)), **kw)


def failed(v) -> set[str]:
    return {c.name for c in v.failures}


def test_clean_run_passes_every_check(clean):
    v = verdict(clean)
    assert [c.name for c in v.checks] == list(CHECKS)
    assert v.passed, [c.reason for c in v.failures]
    assert all(c.status == "pass" and c.reason == "" for c in v.checks)
    assert v.lateral_max_m == 0.0 and v.deviation_max_m == 0.0
    # The trapezoid's ramp is 1 m/s^2 against the 2 m/s^2 limit: half of it.
    assert v.check("body_accel").worst == pytest.approx(0.5, rel=1e-9)
    assert v.check("wheel_accel").worst == pytest.approx(1.0 / 3.0, rel=1e-9)


def test_one_wheel_speed_jump_is_caught(clean):
    v_set = np.array(clean.set_speed)
    v_set[150, 1] += 0.04  # 4 m/s^2 for one period against 3 m/s^2
    v = verdict(edited(clean, set_speed=v_set))
    assert failed(v) == {"wheel_accel"}
    c = v.check("wheel_accel")
    assert c.steps == 2 and c.first_step == 150  # up, then back down
    assert c.worst == pytest.approx(0.04 / 0.03, rel=1e-9)
    assert "t = 1.50 s" in c.reason


def test_limit_tolerance_is_relative_1e6(clean):
    top = PARAMS.limits.max_wheel_speed
    for extra, fails in ((0.5e-6, False), (2e-6, True)):
        v_set = np.array(clean.set_speed)
        # Ramp module 1 to just above the limit (0.01 m/s per period, within 3 m/s^2).
        v_set[:, 0] = np.minimum(0.01 * np.arange(len(clean)), top * (1 + extra))
        v = verdict(edited(clean, set_speed=v_set))
        assert ("wheel_speed" in failed(v)) is fails
        assert "wheel_accel" not in failed(v)


def test_nan_is_caught_without_breaking_the_limit_checks(clean):
    cmd = np.array(clean.cmd_twist)
    cmd[77, 2] = np.nan
    v = verdict(edited(clean, cmd_twist=cmd))
    assert failed(v) == {"finite"}
    c = v.check("finite")
    assert c.steps == 1 and c.first_step == 77 and "NaN" in c.reason
    assert all(np.isfinite(v.check(n).worst) for n in LIMIT_CHECKS)


def test_infinite_pose_is_caught(clean):
    pose = np.array(clean.true_pose)
    pose[300, 0] = np.inf
    v = verdict(edited(clean, true_pose=pose))
    assert {"finite", "divergence"} <= failed(v)


def test_divergence_is_caught(clean):
    pose = np.array(clean.true_pose)
    drift = np.clip((clean.t - 1.0) * 0.4, 0.0, None)  # 0.4 m/s sideways from t = 1 s
    pose[:, 1] += drift
    v = verdict(edited(clean, true_pose=pose))
    assert {"divergence", "convergence"} <= failed(v)
    c = v.check("divergence")
    assert c.first_step == int(np.argmax(drift > 0.5))
    assert v.deviation_max_m == pytest.approx(drift[-1])
    assert v.lateral_max_m == pytest.approx(drift[-1])


def test_start_offset_is_not_a_divergence(clean):
    # Starting 0.45 m off and closing in: no divergence, and converged at the end.
    pose = np.array(clean.true_pose)
    pose[:, 1] += 0.45 * np.exp(-clean.t / 0.3)
    v = verdict(edited(clean, true_pose=pose))
    assert v.passed, [c.reason for c in v.failures]
    assert v.start_deviation_m == pytest.approx(0.45)


def test_a_run_that_stays_off_has_not_converged(clean):
    pose = np.array(clean.true_pose)
    pose[:, 1] += 0.1  # 0.1 m to the left all along: within the divergence bound
    v = verdict(edited(clean, true_pose=pose))
    assert failed(v) == {"convergence"}
    reason = v.check("convergence").reason
    assert "final position error 100.0 mm" in reason and "lateral error 100.0 mm" in reason
    assert v.tail_lateral_max_m == pytest.approx(0.1)


def test_steering_jump_of_two_pi_is_a_violation(clean):
    # Steering set points are continuous: a wrap by 2 pi turns the module a full circle.
    ang = np.array(clean.set_angle)
    ang[250:, 2] += 2 * np.pi
    v = verdict(edited(clean, set_angle=ang))
    assert failed(v) == {"steer_rate"}
    assert v.check("steer_rate").worst == pytest.approx(2 * np.pi / 0.1)


def test_body_accel_is_measured_in_the_world_frame(clean):
    # A constant body twist that spins the robot: zero increments in {B}, but its
    # velocity turns in {W} at v * omega = 0.6 m/s * 3.9 rad/s = 2.34 m/s^2 > 2 (the
    # heading is the one the commands imply, here also the logged one).
    k = len(clean)
    pose = np.array(clean.true_pose)
    pose[:, 2] = pose[0, 2] + 3.9 * (clean.t - clean.t[0])
    cmd = np.tile([0.6, 0.0, 3.9], (k, 1))
    v = verdict(edited(clean, true_pose=pose, ref_pose=pose, cmd_twist=cmd,
                       true_twist=cmd, set_speed=np.full((k, 3), 0.6),
                       act_speed=np.full((k, 3), 0.6)))
    assert "body_accel" in failed(v)
    assert v.check("body_accel").worst == pytest.approx(0.6 * 3.9 / 2.0, rel=1e-3)
    assert v.body_increment_ratio == 0.0


def test_verdict_ignores_the_trackers_bookkeeping(clean):
    k = len(clean)
    liar = {"guard": np.ones(k), "active": np.full(k, 7.0),
            "status": ("fallback_stop",) * k, "horizon": np.ones(k, dtype=int)}
    assert verdict(edited(clean, **liar)).passed
    v_set = np.array(clean.set_speed)
    v_set[100, 0] = 2.5  # over max_wheel_speed, while the books say all is well
    bad = edited(clean, set_speed=v_set, guard=np.zeros(k), status=("optimal",) * k)
    assert {"wheel_speed", "wheel_accel"} <= failed(verdict(bad))
    assert verdict(edited(bad, **liar)).checks == verdict(bad).checks


def test_incomplete_run_fails_and_a_fault_excuses_it(clean):
    short = edited(clean, **{f: getattr(clean, f)[:200] for f in (
        "t", "true_pose", "meas_pose", "pose_valid", "ref_pose", "ref_twist", "kappa_ref",
        "cmd_twist", "true_twist", "set_speed", "set_angle", "act_speed", "act_angle",
        "fk_residual", "horizon", "control_horizon", "compute_us", "call_us", "guard",
        "active", "call_cpu_us")}, status=clean.status[:200])
    v = verdict(short, reference_steps=len(clean))
    assert "complete" in failed(v) and "200 of 401" in v.check("complete").reason
    excused = verdict(short, reference_steps=len(clean), faulted=True)
    assert excused.check("complete").status == "excused"
    assert "complete" not in failed(excused)


def test_slow_steps_count_only_when_a_replay_confirms_them(clean):
    call = np.array(clean.call_us)
    call[[10, 20]] = 5000.0
    slow = edited(clean, call_us=call)
    noisy_replay = clean  # fast everywhere: the slowness was the machine's
    v = verdict(slow, replays=[noisy_replay])
    assert v.passed and v.slow_steps == 2 and v.slow_steps_confirmed == 0
    again = np.array(clean.call_us)
    again[20] = 3000.0
    v = verdict(slow, replays=[edited(clean, call_us=again)])
    assert failed(v) == {"step_time"}
    assert v.slow_steps_confirmed == 1 and v.check("step_time").first_step == 20
    assert v.check("step_time").worst == pytest.approx(3.0)
    # Without a replay nothing is confirmed: counted, not failed.
    v = verdict(slow)
    assert v.passed and v.slow_steps == 2 and v.step_max_us == 5000.0


def test_a_preempted_step_is_not_slow_library_work(clean):
    # Wall time 5 ms in the run and in the replay, CPU time 0.3 ms: the OS ran other
    # processes; the tracker's own work was fast.
    call = np.array(clean.call_us)
    call[30] = 5000.0
    cpu = np.full(len(clean), 50.0)
    cpu[30] = 300.0
    preempted = edited(clean, call_us=call, call_cpu_us=cpu)
    v = verdict(preempted, replays=[preempted])
    assert v.passed and v.slow_steps == 0 and v.step_max_us == 5000.0
    # Slow CPU in the run and its replay: the tracker's.
    cpu[30] = 2500.0
    slow = edited(clean, call_us=call, call_cpu_us=cpu)
    v = verdict(slow, replays=[slow])
    assert failed(v) == {"step_time"} and v.slow_steps_confirmed == 1


def test_a_replay_with_other_commands_fails_the_replay_check(clean):
    cmd = np.array(clean.cmd_twist)
    cmd[5, 0] += 1e-12
    v = verdict(clean, replays=[edited(clean, cmd_twist=cmd)])
    assert failed(v) == {"replay"}


def test_check_settings_are_validated():
    with pytest.raises(ConfigError, match="tail_fraction"):
        CheckSettings(tail_fraction=1.5)
    with pytest.raises(ConfigError, match="rel_tol"):
        CheckSettings(rel_tol=-1.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_path_errors_match_shapely(seed):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(size=(12, 2)), axis=0)
    path[4] = path[3]  # a repeated vertex (the robot at rest)
    points = rng.normal(size=(40, 2)) * 3
    mine = path_errors(points, path, chunk=7)
    line = shapely.LineString(path)
    oracle = np.array([line.distance(shapely.Point(p)) for p in points])
    np.testing.assert_allclose(np.abs(mine), oracle, atol=1e-12)
