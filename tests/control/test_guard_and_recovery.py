"""The final guard is a counted safety net that a feasible reference at the robot's
limits does not need, and the error cap is what lets a 0.1 s horizon recover from a
large start offset."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin, run_loop, straight

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, ModuleStates, Pose

PAPER = RobotParams.paper()


def test_a_reference_at_the_speed_limit_needs_no_guard() -> None:
    # Along x (a vertex of the inscribed 16-gon) at the full body speed, started 5 cm
    # behind: the QP's rows alone keep the command on or inside the speed circle.
    vmax = PAPER.limits.max_body_speed
    traj = straight(length=3.0, speed=vmax)
    tracker = make_tracker(PAPER, TrackerConfig(), "mpc")
    start = Pose.from_array(traj.states[0] + np.array([-0.05, 0.0, 0.0]))
    _, twists, infos = run_loop(tracker, traj, start, steps=150)
    assert np.max(np.hypot(twists[:, 0], twists[:, 1])) <= vmax * (1.0 + 1e-9)
    # It drives at the limit (so the rows, not slack in the reference, held it) ...
    assert np.max(np.hypot(twists[:, 0], twists[:, 1])) >= vmax * (1.0 - 1e-6)
    # ... and the guard never changed a command.
    assert sum(i.extra["guard"] for i in infos) == 0.0
    assert tracker.guard_count == 0  # type: ignore[attr-defined]


def test_the_guard_counts_when_it_acts() -> None:
    # A start above the speed limit: the increment box keeps the QP's command near the
    # start twist, beyond the limit; the guard clips it, and says so.
    vmax = PAPER.limits.max_body_speed
    traj = straight(length=2.0, speed=1.0)
    tracker = make_tracker(PAPER, TrackerConfig(), "mpc")
    tracker.reset(traj, Pose.from_array(traj.states[0]),  # type: ignore[call-arg]
                  initial_twist=BodyTwist(1.2 * vmax, 0.0, 0.0))
    cmd, info = tracker.compute(0, Pose.from_array(traj.states[0]))
    assert info.extra["guard"] == 1.0
    assert tracker.guard_count == 1  # type: ignore[attr-defined]
    assert np.hypot(cmd.twist.vx, cmd.twist.vy) <= vmax * (1.0 + 1e-9)


def test_the_module_models_guard_counts_its_own_clip() -> None:
    # The module model has no commander after it: wheels started 20 % above their speed
    # limit are clipped by the guard alone, and that period is counted.
    vw = PAPER.limits.max_wheel_speed
    n = PAPER.n_modules
    traj = straight(length=2.0, speed=1.0)
    tracker = make_tracker(PAPER, TrackerConfig(model="module"), "mpc")
    tracker.reset(traj, Pose.from_array(traj.states[0]),  # type: ignore[call-arg]
                  initial_modules=ModuleStates(np.full(n, 1.2 * vw), np.zeros(n)))
    cmd, info = tracker.compute(0, Pose.from_array(traj.states[0]))
    assert info.extra["guard"] == 1.0
    assert tracker.guard_count == 1  # type: ignore[attr-defined]
    assert np.max(np.abs(cmd.modules.speeds)) <= vw * (1.0 + 1e-9)


@pytest.mark.parametrize("model", ["body", "module"])
def test_recovers_from_a_40cm_offset_at_full_speed(model: str) -> None:
    # figure-eight at the robot's speed, 0.4 m to the side: measured with the 10 cm cap
    # (TrackerConfig.error_cap) 0.400 m largest error and 0.0 mm at the end for both
    # models; without it the body model ran 1.0 m off and ended 353 mm away.
    traj = builtin("figure-eight")
    tracker = make_tracker(PAPER, TrackerConfig(model=model), "dmpc")
    off = np.array([0.0, 0.4, 0.0])
    poses, _, _ = run_loop(tracker, traj, Pose.from_array(traj.states[0] + off))
    err = np.hypot(*(poses[:, :2] - traj.states[: len(poses), :2]).T)
    assert err.max() <= 0.4 + 0.02
    assert err[-1] <= 5e-3


@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_recovers_from_a_quarter_turn_and_40cm_off(model: str, sign: float) -> None:
    # Started 0.42 m and 90 degrees off the circle (inside the recovery envelope of the
    # trackers issue: 0.5 m, 90 degrees).  Measured: both models end on the reference
    # (< 1e-4 m, < 1e-3 deg) with the largest error the start's 0.42-0.50 m.  Before the
    # module model wrote the reference's wheel commands in the robot's own heading its
    # wheel-angle cost fought the motion that closes the position error: a stress case
    # from 0.48 m / 90 degrees ended 60 mm off, the error growing while the heading
    # recovered.
    traj = builtin("circle")
    tracker = make_tracker(PAPER, TrackerConfig(model=model), "dmpc")
    off = np.array([0.3, 0.3 * sign, sign * np.pi / 2])
    poses, _, _ = run_loop(tracker, traj, Pose.from_array(traj.states[0] + off))
    err = np.hypot(*(poses[:, :2] - traj.states[: len(poses), :2]).T)
    head = np.abs(np.angle(np.exp(1j * (poses[:, 2] - traj.states[: len(poses), 2]))))
    assert err.max() <= np.hypot(0.3, 0.3) + 0.1  # no excursion beyond the start's
    assert err[-1] <= 1e-3
    assert np.degrees(head[-1]) <= 0.1


def test_module_reference_window_follows_the_robots_heading() -> None:
    # The wheel commands of the reference at heading error he realise the reference's
    # twist turned by -he: the same world velocity from a body turned by he.
    from triswerve.control.mpc import LtvMpc

    mpc = LtvMpc(PAPER, TrackerConfig(model="module"))
    traj = builtin("figure-eight")
    mpc.reset(traj, Pose.from_array(traj.states[0]))
    model = mpc.model
    ref = mpc.reference
    k, he = 200, 1.2
    _, urw = model.reference_window(ref, k, 8, ref.controls[k - 1], ref.controls[k - 1],
                                    heading_error=he)
    tw = model.twists(urw)
    c, s = np.cos(he), np.sin(he)
    world = np.stack([c * tw[:, 0] - s * tw[:, 1], s * tw[:, 0] + c * tw[:, 1]], axis=1)
    np.testing.assert_allclose(world, ref.twists[k : k + 8, :2], atol=1e-9)
    np.testing.assert_allclose(tw[:, 2], ref.twists[k : k + 8, 2], atol=1e-9)
