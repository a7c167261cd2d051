"""One log protocol for the three log types: RunLog, EvaluatedLog and RunTrace are each a
PoseHistory, checked at run time (runtime_checkable isinstance) and statically (this file
is in mypy's ``files``: the annotated assignments below fail ``mypy`` if a type stops
satisfying its protocol, and the ``type: ignore`` lines fail it, as unused ignores, if a
type starts satisfying one it must not)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from triswerve.analysis.evaluate import EvaluatedLog, evaluate_log
from triswerve.analysis.history import CurvatureHistory, PoseHistory, SolverHistory
from triswerve.analysis.metrics import compute_metrics, metrics_from_log
from triswerve.analysis.pose_log import pose_log_from_samples
from triswerve.experiments.tasks import RunTrace
from triswerve.reference.builtin import builtin_trajectory
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import load_robot
from triswerve.sim.runlog import RunLog
from triswerve.tracking import track
from triswerve.types import FloatArray


@dataclass(frozen=True)
class MyLog:
    """A user's own record: no base class, just the attributes."""

    t: FloatArray
    true_pose: FloatArray
    horizon: None = None


@pytest.fixture(scope="module")
def run() -> tuple[RunLog, Trajectory]:
    params = load_robot("paper")
    traj = builtin_trajectory("circle", params)
    return track(params, traj, controller="dmpc", plant="kinematic", seed=0,
                 initial_offset=(0.05, -0.03, 0.2)).log, traj


def _trace(log: RunLog) -> RunTrace:
    z = np.zeros(len(log))
    return RunTrace(t=log.t, true_pose=log.true_pose, lateral=z, heading=z,
                    kappa=log.kappa_ref, kappa_lookahead=z,
                    horizon=log.horizon.astype(float), compute_us=log.compute_us)


def _evaluated(log: RunLog, traj: Trajectory) -> EvaluatedLog:
    return evaluate_log(pose_log_from_samples(log.t, log.true_pose, "sim"), traj).log


def test_the_three_log_types_are_pose_histories(run: tuple[RunLog, Trajectory]) -> None:
    log, traj = run
    ev, trace = _evaluated(log, traj), _trace(log)
    # Static: mypy checks these assignments (and the ignored ones must stay errors).
    as_run: SolverHistory = log
    as_curv: CurvatureHistory = ev
    as_pose: PoseHistory = trace
    not_solver: SolverHistory = ev  # type: ignore[assignment]
    not_curv: CurvatureHistory = trace  # type: ignore[assignment]
    mine: PoseHistory = MyLog(t=log.t, true_pose=log.true_pose)
    for x in (as_run, as_curv, as_pose, mine, log, ev, trace):
        assert isinstance(x, PoseHistory)
    assert isinstance(log, CurvatureHistory) and isinstance(log, SolverHistory)
    assert isinstance(ev, CurvatureHistory) and not isinstance(not_solver, SolverHistory)
    assert not isinstance(not_curv, CurvatureHistory) and not isinstance(trace, SolverHistory)
    assert not isinstance(log.true_pose, PoseHistory)


def test_metrics_of_a_run_log_summarise_its_solver(run: tuple[RunLog, Trajectory]) -> None:
    log, traj = run
    m = metrics_from_log(log, traj)
    direct = compute_metrics(log.t, log.true_pose, traj, compute_us=log.compute_us,
                             horizons=log.horizon, statuses=log.status)
    assert m == direct
    assert m.solve_time_median_us is not None and m.solve_time_median_us > 0
    assert m.horizon_min is not None and m.horizon_max is not None
    assert 1 <= m.horizon_min <= m.horizon_max
    assert m.lateral_error_max_m > 0.01  # the start offset shows


def test_every_log_type_gives_the_run_logs_path_metrics(
        run: tuple[RunLog, Trajectory]) -> None:
    log, traj = run
    full = metrics_from_log(log, traj)
    path_only = replace(full, solve_time_median_us=None, solve_time_p99_us=None,
                        solve_time_max_us=None, solver_failures=0)
    ev = _evaluated(log, traj)
    assert np.array_equal(ev.t, log.t)
    assert metrics_from_log(ev, traj) == replace(path_only, horizon_min=None,
                                                 horizon_mean=None, horizon_max=None)
    assert metrics_from_log(_trace(log), traj) == path_only
    mine = metrics_from_log(MyLog(t=log.t, true_pose=log.true_pose), traj)
    assert mine.lateral_error_max_m == full.lateral_error_max_m
    assert mine.horizon_mean is None and math.isfinite(mine.heading_error_rmse_deg)


def test_the_evaluation_reports_the_same_metrics_as_metrics_from_log(
        run: tuple[RunLog, Trajectory]) -> None:
    log, traj = run
    ev = evaluate_log(pose_log_from_samples(log.t, log.true_pose, "sim"), traj)
    assert ev.metrics == metrics_from_log(ev.log, traj)
