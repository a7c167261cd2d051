"""The serial timing pass replays a run's controller exactly (same commands), under both
accountings, and its comparisons state a difference only beyond the measured spread."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.experiments.arcs import arc_trajectory
from triswerve.experiments.tasks import ControllerSpec, RunTask, run_task
from triswerve.experiments.timing import (
    ReplayMismatch,
    TimingStats,
    compare,
    replay_timing,
    timing_pass,
)
from triswerve.robot.params import load_robot


def test_replay_reproduces_the_run_and_times_every_step() -> None:
    task = RunTask("arc", load_robot("paper"), arc_trajectory(3.0, lead_in=0.5, arc_length=0.5),
                   "actuated", ControllerSpec("dmpc", nc=5), seed=4)
    res = run_task(task)
    assert res.meas_pose is not None and res.cmd_twist is not None
    us, reset = replay_timing(task, res.meas_pose, res.cmd_twist)  # raises unless identical
    assert us.shape == (len(task.trajectory),) and np.all(us > 0) and reset > 0
    online, reset_online = replay_timing(task, res.meas_pose, res.cmd_twist, "online")
    assert online.shape == us.shape and reset_online == 0.0
    bad = res.cmd_twist.copy()
    bad[10, 2] += 1e-9
    with pytest.raises(ReplayMismatch):
        replay_timing(task, res.meas_pose, bad)
    bad[10, 2] += 1e-6
    with pytest.raises(ReplayMismatch, match="online"):
        replay_timing(task, res.meas_pose, bad, "online")
    stats = timing_pass([task], {task.key: res}, repeats=2)[task.key]
    for acc in ("prebuilt", "online"):
        st = stats[acc]
        assert st.steps == len(task.trajectory) and st.repeats == 2
        assert 0 < st.median_us <= st.p99_us <= st.p999_us <= st.max_us
        assert st.spread_us >= 0
    assert stats["prebuilt"].amortised_us == pytest.approx(stats["prebuilt"].reset_us
                                                           / len(task.trajectory))


def test_stats_take_the_least_disturbed_repetition() -> None:
    base = np.linspace(100.0, 110.0, 1000)
    noisy = base.copy()
    noisy[::7] += 500.0  # a repetition hit by load spikes
    st = TimingStats.from_samples([base + 3.0, noisy, base], [900.0, 800.0, 1000.0])
    assert st.median_us == pytest.approx(np.median(base))
    meds = [np.median(base + 3.0), np.median(noisy), np.median(base)]
    assert st.spread_us == pytest.approx(max(meds) - min(meds))
    assert st.max_us == pytest.approx(110.0)  # the spikes hit one repetition only
    assert st.reset_us == 800.0 and st.repeats == 3 and st.steps == 1000


def test_compare_needs_a_difference_beyond_the_spreads() -> None:
    assert compare(100.0, 2.0, 150.0, 3.0) == -1
    assert compare(150.0, 2.0, 100.0, 3.0) == 1
    assert compare(100.0, 10.0, 115.0, 10.0) == 0  # inside the spreads
    assert compare(100.0, 0.0, 108.0, 0.0) == 0  # inside the 5 % floor
    assert compare(float("nan"), 0.0, 1.0, 0.0) == 0
