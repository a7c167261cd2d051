"""The closed-loop runner: one row per step, exact CSV round trip, offsets, dropout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from triswerve.errors import ConfigError
from triswerve.sim.actuated import ActuatedPlant
from triswerve.sim.config import PlantConfig, SensorConfig
from triswerve.sim.kinematic import KinematicPlant
from triswerve.sim.runlog import RunLog
from triswerve.sim.runner import initial_pose, run_closed_loop


def test_one_row_per_step_and_perfect_model_tracks_exactly(paper, make_tracker, circle):
    traj = circle(radius=1.0, speed=0.5, turns=0.5)
    calls = []
    log = run_closed_loop(KinematicPlant(paper), make_tracker(paper), traj, seed=0,
                          progress=lambda d, t, w: calls.append((d, t)))
    assert len(log) == len(traj)
    np.testing.assert_array_equal(log.t, traj.t)
    # Feedforward of exact controls on the exact model: no error at all (float noise only).
    assert np.max(np.abs(log.true_pose - traj.states)) < 1e-9
    assert calls[-1] == (len(traj), len(traj)) and len(calls) <= 101
    assert log.solver_failures == 0 and log.n_modules == 3


def test_csv_round_trip_is_exact(tmp_path, paper, make_tracker, figure_eight):
    traj = figure_eight(period=3.0)
    log = run_closed_loop(ActuatedPlant(paper, PlantConfig()), make_tracker(paper), traj,
                          seed=5, initial_offset=(0.02, -0.01, 0.05))
    path = tmp_path / "log.csv"
    log.to_csv(path)
    back = RunLog.from_csv(path)
    assert len(back) == len(log)
    for name in log.__dataclass_fields__:
        a, b = getattr(log, name), getattr(back, name)
        if name == "status":
            assert a == b
        else:
            assert np.array_equal(a, b), name
    header = path.read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "x", "y", "theta"] and header[-1] == "status"
    assert {"v_set_3", "delta_set_1", "v_act_2", "delta_act_3", "np", "nc"} <= set(header)


def test_initial_offset_frames(paper, from_states):
    st = np.array([[1.0, 2.0, math.pi / 2], [1.0, 2.01, math.pi / 2]])
    traj = from_states(st)
    p = initial_pose(traj, (0.1, 0.2, 0.3), "reference")
    assert (p.x, p.y, p.theta) == pytest.approx((1.0 - 0.2, 2.0 + 0.1, math.pi / 2 + 0.3))
    p = initial_pose(traj, (0.1, 0.2, 0.3), "world")
    assert (p.x, p.y, p.theta) == pytest.approx((1.1, 2.2, math.pi / 2 + 0.3))
    with pytest.raises(ConfigError, match="initial offset"):
        initial_pose(traj, (0.1, math.nan, 0.0))
    with pytest.raises(ConfigError, match="frame"):
        initial_pose(traj, (0, 0, 0), "robot")  # type: ignore[arg-type]


def test_offset_start_converges_under_feedback(paper, make_tracker, circle):
    traj = circle(radius=1.0, speed=0.5, turns=0.5)
    log = run_closed_loop(ActuatedPlant(paper, PlantConfig()), make_tracker(paper), traj,
                          seed=1, initial_offset=(0.0, 0.05, 0.0))
    np.testing.assert_allclose(log.true_pose[0], traj.states[0] + [0.0, 0.05, 0.0], atol=1e-12)
    err = np.hypot(*(log.true_pose[-50:, :2] - traj.states[-50:, :2]).T)
    assert err.max() < 0.02


def test_dropout_is_dead_reckoned_from_odometry(paper, make_tracker, circle):
    traj = circle(radius=1.0, speed=0.5, turns=0.5)
    sensors = SensorConfig(pose_rate_hz=10.0)  # a pose only every 10th period
    log = run_closed_loop(ActuatedPlant(paper, PlantConfig(sensors=sensors)),
                          make_tracker(paper), traj, seed=2)
    assert log.pose_valid.sum() == pytest.approx(len(log) / 10, abs=1)
    # Between updates the estimate follows encoders + gyro: it stays near the truth.
    gap = np.hypot(*(log.meas_pose[:, :2] - log.true_pose[:, :2]).T)
    assert gap.max() < 0.01
    assert np.max(np.hypot(*(log.true_pose[:, :2] - traj.states[:, :2]).T)) < 0.05


def test_dt_mismatch_is_rejected(paper, make_tracker, circle):
    traj = circle(dt=0.02, turns=0.1)
    with pytest.raises(ConfigError, match="control period"):
        run_closed_loop(KinematicPlant(paper), make_tracker(paper), traj)


def test_four_module_robot_runs_and_logs_four_modules(tmp_path, make_tracker, figure_eight):
    from triswerve.robot.params import load_robot

    params = load_robot("swerve4")
    traj = figure_eight(size=1.5, period=10.0)
    log = run_closed_loop(ActuatedPlant(params, PlantConfig()), make_tracker(params), traj,
                          seed=0)
    assert log.n_modules == 4 and log.set_speed.shape == (len(traj), 4)
    # This test curve starts at full speed from rest: the robot falls behind at first
    # (acceleration limit), then catches up.
    err = np.hypot(*(log.true_pose[:, :2] - traj.states[:, :2]).T)
    assert np.max(err[traj.t > 2.0]) < 0.01
    log.to_csv(tmp_path / "log.csv")
    assert "delta_act_4" in (tmp_path / "log.csv").read_text().splitlines()[0]


def test_a_tracker_without_a_horizon_fills_only_what_it_has() -> None:
    """A non-MPC tracker reports a SolveInfo with just its status: the log records no
    horizon (0) and the metrics report none, instead of dummy numbers."""
    from triswerve.analysis.metrics import metrics_from_log
    from triswerve.reference import load_trajectory
    from triswerve.robot.modules import ModuleCommander
    from triswerve.robot.params import RobotParams
    from triswerve.sim.factory import make_plant
    from triswerve.types import BodyTwist, ControlCommand, SolveInfo

    params = RobotParams.paper()
    traj = load_trajectory("straight", params)

    class Feedforward:
        """Applies the reference twist: no model, no horizon."""

        def reset(self, trajectory, initial_pose):  # type: ignore[no-untyped-def]
            self.cmd = ModuleCommander(params)
            self.traj = trajectory

        def compute(self, k, pose):  # type: ignore[no-untyped-def]
            u = BodyTwist.from_array(self.traj.controls[min(k, len(self.traj) - 1)])
            cmd: ControlCommand = self.cmd.command(u)
            return cmd, SolveInfo(status="optimal")

    log = run_closed_loop(make_plant(params, "kinematic"), Feedforward(), traj, seed=0)
    assert len(log) == len(traj) and np.all(log.horizon == 0)
    m = metrics_from_log(log, traj)
    assert m.horizon_min is None and m.horizon_mean is None


def test_cpu_time_is_logged_and_older_layouts_still_read(tmp_path, paper, make_tracker,
                                                         figure_eight):
    import csv

    log = run_closed_loop(ActuatedPlant(paper, PlantConfig()), make_tracker(paper),
                          figure_eight(period=3.0), seed=1)
    cpu, wall = np.asarray(log.call_cpu_us), np.asarray(log.call_us)
    assert np.all(np.isfinite(cpu)) and np.all(cpu > 0.0)
    assert np.all(cpu <= wall * 1.05 + 50.0)  # a thread's CPU time within its wall time
    path = tmp_path / "log.csv"
    log.to_csv(path)
    rows = list(csv.reader(path.open()))
    for drop in (["call_cpu_us"], ["guard", "active", "call_cpu_us"]):
        keep = [i for i, h in enumerate(rows[0]) if h not in drop]
        old = tmp_path / f"old{len(drop)}.csv"
        with old.open("w", newline="") as f:
            csv.writer(f).writerows([[r[i] for i in keep] for r in rows])
        back = RunLog.from_csv(old)
        assert np.all(np.isnan(back.call_cpu_us))
        assert np.array_equal(back.call_us, log.call_us)
        assert np.array_equal(back.guard, log.guard if len(drop) == 1 else np.zeros(len(log)))
