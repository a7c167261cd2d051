"""The serial timing pass replays a run's controller exactly (same commands)."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.experiments.arcs import arc_trajectory
from triswerve.experiments.tasks import ControllerSpec, RunTask, run_task
from triswerve.experiments.timing import ReplayMismatch, replay_timing, timing_pass
from triswerve.robot.params import load_robot


def test_replay_reproduces_the_run_and_times_every_step() -> None:
    task = RunTask("arc", load_robot("paper"), arc_trajectory(3.0, lead_in=0.5, arc_length=0.5),
                   "actuated", ControllerSpec("dmpc", nc=5), seed=4)
    res = run_task(task)
    assert res.meas_pose is not None and res.cmd_twist is not None
    us = replay_timing(task, res.meas_pose, res.cmd_twist)  # raises unless identical
    assert us.shape == (len(task.trajectory),) and np.all(us > 0)
    bad = res.cmd_twist.copy()
    bad[10, 2] += 1e-9
    with pytest.raises(ReplayMismatch):
        replay_timing(task, res.meas_pose, bad)
    stats = timing_pass([task], {task.key: res}, repeats=2)[task.key]
    assert stats.steps == 2 * len(task.trajectory)
    assert 0 < stats.median_us <= stats.p99_us
