"""Solver failure: the shifted previous plan, then a controlled stop; never NaN, never
outside the limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ctl_helpers import builtin

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.control.qp import DaqpSolver, FailingSolver
from triswerve.geometry import se2_exp_step
from triswerve.robot.params import RobotParams
from triswerve.types import Pose

PAPER = RobotParams.paper()


@pytest.mark.parametrize("model", ["body", "module"])
def test_failure_falls_back_to_shifted_plan_then_stop(model: str) -> None:
    traj = builtin("circle")
    nc = 5
    fail = set(range(100, 140))  # 40 failed solves in a row from step 100
    solver = FailingSolver(DaqpSolver(), fail)
    cfg = TrackerConfig(model=model, control_horizon=nc)
    tracker = make_tracker(PAPER, cfg, "mpc", solver=solver)
    x = traj.states[0] + np.array([0.03, -0.02, 0.05])
    tracker.reset(traj, Pose.from_array(x))
    lo, hi = tracker.model.lower, tracker.model.upper  # type: ignore[attr-defined]
    bound = tracker.increment_bounds()  # type: ignore[attr-defined]
    u_prev = tracker.last_control  # type: ignore[attr-defined]
    statuses = []
    for k in range(200):
        cmd, info = tracker.compute(k, Pose.from_array(x))
        u = tracker.last_control  # type: ignore[attr-defined]
        statuses.append(info.status)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(cmd.twist.as_array()))
        assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)
        inc = tracker.applied_increment(u, u_prev)  # type: ignore[attr-defined]
        assert np.all(np.abs(inc) <= bound + 1e-12)
        if k in fail:
            assert info.extra.get("qp_failed") == 1.0
        u_prev = u
        x = se2_exp_step(x, cmd.twist.as_array(), traj.dt)
    # The stored plan covers Nc steps: Nc - 1 shifted increments, then the stop.
    assert statuses[100 : 100 + nc - 1] == ["fallback_shifted"] * (nc - 1)
    assert statuses[100 + nc - 1 : 140] == ["fallback_stop"] * (40 - nc + 1)
    assert statuses[:100] == ["optimal"] * 100 and statuses[140:] == ["optimal"] * 60


def test_stop_fallback_brings_the_robot_to_rest() -> None:
    traj = builtin("straight")
    tracker = make_tracker(PAPER, TrackerConfig(), "mpc",
                           solver=FailingSolver(DaqpSolver(), set(range(150, 10_000))))
    x = traj.states[0].copy()
    tracker.reset(traj, Pose.from_array(x))
    for k in range(400):
        cmd, info = tracker.compute(k, Pose.from_array(x))
        x = se2_exp_step(x, cmd.twist.as_array(), traj.dt)
    speed_at_failure = float(np.hypot(*traj.controls[150, :2]))
    assert speed_at_failure > 1.0
    # Decelerating at max_body_accel = 2 m/s^2 stops from < 1.5 m/s within 0.75 s.
    assert info.status == "fallback_stop"
    np.testing.assert_allclose(tracker.last_control, 0.0, atol=1e-12)  # type: ignore[attr-defined]


def test_bad_pose_is_a_fallback_not_an_exception() -> None:
    traj = builtin("circle")
    tracker = make_tracker(PAPER, TrackerConfig(), "mpc")
    tracker.reset(traj, Pose.from_array(traj.states[0]))
    for k in range(10):
        tracker.compute(k, Pose.from_array(traj.states[k]))
    cmd, info = tracker.compute(10, Pose(math.nan, 0.0, 0.0))
    assert info.status == "fallback_shifted"
    assert np.all(np.isfinite(cmd.twist.as_array()))
