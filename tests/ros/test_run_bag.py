"""A run written as MCAP by ``track --mcap`` reads back: every topic, poses to 1e-9, and
``evaluate`` on the bag equals ``evaluate`` on the run's log.csv."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from triswerve.cli import main
from triswerve.robot.params import load_robot
from triswerve.ros import RUN_TOPICS, bag_topics, load_bag_path, load_bag_poses
from triswerve.sim.runlog import RunLog


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run")
    assert main(["track", "--trajectory", "circle", "--plant", "actuated", "--controller",
                 "mpc", "--horizon", "8", "--initial-offset", "0.03,-0.02,0.05",
                 "--mcap", str(out / "run.mcap"), "--export-tum", "--out", str(out)]) == 0
    return out


def test_run_bag_round_trip(run: Path) -> None:
    bag = run / "run.mcap"
    log = RunLog.from_csv(run / "log.csv")
    topics = dict(RUN_TOPICS)
    del topics["/map/obstacles"]
    assert bag_topics(bag) == topics
    true = load_bag_poses(bag, "/ground_truth/odom")
    assert np.max(np.abs(true.poses - log.true_pose)) < 1e-9
    assert np.max(np.abs(true.t - log.t)) < 1e-9
    meas = load_bag_poses(bag, "/odom")
    assert np.max(np.abs(meas.poses - log.meas_pose)) < 1e-9
    tf = load_bag_poses(bag, "/tf", frames=("map", "base_link"))
    assert np.max(np.abs(tf.poses - log.true_pose)) < 1e-9
    xy, heading = load_bag_path(bag, "/reference/path")
    assert heading is not None and len(xy) > 100
    with AnyReader([bag]) as reader:
        conns = {c.topic: c for c in reader.connections}
        states = [reader.deserialize(raw, c.msgtype)
                  for c, _, raw in reader.messages([conns["/joint_states"]])]
        setp = [reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages([conns["/joint_states/setpoint"]])]
        horizon = [reader.deserialize(raw, c.msgtype).data
                   for c, _, raw in reader.messages([conns["/controller/horizon"]])]
        diag = [reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages([conns["/controller/diagnostics"]])]
        cmd = [reader.deserialize(raw, c.msgtype)
               for c, _, raw in reader.messages([conns["/cmd_vel"]])]
    n = log.n_modules
    assert len(states) == len(log)
    assert states[0].name[:n] == [f"module_{i + 1}_steering" for i in range(n)]
    assert np.allclose([s.position[:n] for s in states], log.act_angle, atol=1e-12)
    radius = load_robot("paper").wheel_radius
    assert np.allclose([s.velocity[n:] for s in setp], log.set_speed / radius, atol=1e-12)
    assert np.allclose([s.position[:n] for s in setp], log.set_angle, atol=1e-12)
    assert np.array_equal(horizon, log.horizon)
    assert [d.status[0].message for d in diag] == list(log.status)
    assert np.allclose([[c.linear.x, c.linear.y, c.angular.z] for c in cmd], log.cmd_twist,
                       atol=1e-12)


def test_evaluate_bag_equals_csv(run: Path, tmp_path: Path) -> None:
    def summary(log: str, *extra: str) -> dict:
        out = tmp_path / str(len(list(tmp_path.iterdir())))
        assert main(["evaluate", "--log", log, *extra, "--reference", "circle",
                     "--out", str(out)]) == 0
        return json.loads((out / "summary.json").read_text())

    got = summary(str(run / "run.mcap"), "--topic", "/ground_truth/odom")
    want = summary(str(run / "log.csv"))
    tum = summary(str(run / "executed.tum"))
    for k in ("lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg",
              "along_track_error_rmse_m", "steps"):
        assert got[k] == pytest.approx(want[k], abs=1e-9, rel=0), k
        # TUM is written with 9 decimals: equal to the rounding.
        assert tum[k] == pytest.approx(want[k], abs=1e-6, rel=0), k


def test_mcap_option_checked_before_the_run(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["track", "--trajectory", "circle", "--mcap", str(tmp_path / "run.bag"),
               "--out", str(tmp_path)])
    assert rc == 2
    assert "expected a file name ending in .mcap" in capsys.readouterr().err
    assert not (tmp_path / "summary.json").exists()


def test_stress_case_bags_reproduce_the_cases_run(tmp_path: Path) -> None:
    from triswerve.analysis.evaluate import evaluate_log
    from triswerve.robot.params import RobotParams
    from triswerve.stress.campaign import CampaignSettings, run_campaign
    from triswerve.stress.report import write_case_bags

    params = RobotParams.paper()
    result = run_campaign(CampaignSettings(runs=1, seed=7, plants=("kinematic",),
                                           models=("body",), controllers=("mpc",)),
                          params=params)
    (outcome,) = result.outcomes
    (bag,) = write_case_bags(result.outcomes, tmp_path, params)
    assert bag == tmp_path / "failures" / "0" / "run.mcap"
    assert outcome.case is not None and outcome.summary is not None
    ev = evaluate_log(load_bag_poses(bag, "/ground_truth/odom"), outcome.case.reference,
                      time_offset=0.0, window=None)
    for k in ("lateral_error_max_m", "heading_error_max_deg", "along_track_error_rmse_m"):
        assert getattr(ev.metrics, k) == pytest.approx(outcome.summary[k], abs=1e-9, rel=0), k


def test_reproduce_table2_bags(tmp_path: Path) -> None:
    from triswerve.analysis.evaluate import evaluate_log
    from triswerve.experiments.reproduce import (
        _experiment_tasks,
        bag_name,
        baseline_spec,
        experiment_trajectories,
        write_task_bags,
    )
    from triswerve.experiments.settings import tiny_settings
    from triswerve.experiments.tasks import run_task
    from triswerve.robot.params import RobotParams

    params, cfg = RobotParams.paper(), tiny_settings()
    trajs = experiment_trajectories(params, cfg)
    tasks = [t for t in _experiment_tasks(params, "kinematic", trajs, [baseline_spec(cfg)],
                                          cfg.seed) if "/straight/total/" in str(t.key)]
    (bag,) = write_task_bags(tasks, tmp_path)
    assert bag.name == bag_name(tasks[0].key) and bag.name.startswith("straight-total-MPC")
    want = run_task(tasks[0]).metrics
    log = load_bag_poses(bag, "/ground_truth/odom")
    got = evaluate_log(log, tasks[0].trajectory, time_offset=0.0, window=None).metrics
    assert got.lateral_error_max_m == pytest.approx(want.lateral_error_max_m, abs=1e-9, rel=0)
