"""Closed loop: DMPC on the MuJoCo plant, through the factory, the runner and the CLI.

Lateral max measured on this machine (default DMPC config, default noisy sensors,
seeds 0-2): straight 0.22-0.27 mm, figure-eight 1.7-1.9 mm; on the ``actuated`` plant
with the same nominal lags 0.2-0.25 mm and 1.6-1.7 mm.  The bounds (5 mm, 10 mm)
leave room for controller retuning and the noise, and are still small against the
0.3 m wide footprint: a plant regression such as wheels hopping off the floor (stiff
servos did that at 3 m/s^2) shows up against them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from triswerve.analysis.metrics import metrics_from_log
from triswerve.cli import main
from triswerve.control.factory import make_tracker
from triswerve.reference import load_trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.factory import make_plant
from triswerve.sim.mujoco_plant import MujocoPlant
from triswerve.sim.runner import run_closed_loop

PAPER = RobotParams.paper()


@pytest.mark.parametrize(("name", "bound", "seed"), [
    ("straight", 0.005, 0), ("figure-eight", 0.010, 0), ("figure-eight", 0.010, 2)])
def test_dmpc_on_mujoco_has_bounded_lateral_error(name: str, bound: float, seed: int) -> None:
    traj = load_trajectory(name, PAPER)
    plant = make_plant(PAPER, "mujoco")
    assert isinstance(plant, MujocoPlant)
    log = run_closed_loop(plant, make_tracker(PAPER, None, "dmpc"), traj, seed=seed)
    assert len(log) == len(traj)
    m = metrics_from_log(log, traj)
    assert m.lateral_error_max_m < bound, f"{name}: {m.lateral_error_max_m * 1e3:.2f} mm"
    assert m.solver_failures == 0
    # The robot really drove the path: at the last reference sample it is near the end
    # (53-65 mm measured: the along-track lag of the delays at speed).
    assert np.hypot(*(log.true_pose[-1, :2] - traj.states[-1, :2])) < 0.1


def test_four_module_robot_tracks_on_mujoco() -> None:
    p = RobotParams.swerve4()
    traj = load_trajectory("circle", p)
    log = run_closed_loop(make_plant(p, "mujoco"), make_tracker(p, None, "dmpc"), traj, seed=0)
    assert len(log) == len(traj) and log.n_modules == 4
    assert metrics_from_log(log, traj).lateral_error_max_m < 0.03


def test_track_cli_with_mujoco_faults_and_video(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    from triswerve.analysis.video import rendering_available

    out = tmp_path / "run"
    video = tmp_path / "run.gif"
    rc = main(["track", "--trajectory", "circle", "--plant", "mujoco", "--out", str(out),
               "--fault", "stuck_module:module=1,angle=0.5,start=1", "--video", str(video)])
    assert rc == 4  # the run did not complete: a failed run, with one line saying why
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "mujoco" and summary["faults"] == ["stuck_module"]
    assert summary["completed"] is False and summary["safety_stop_reason"] == "steering"
    assert 1.0 < summary["safety_stop_time_s"] < 1.6
    captured = capsys.readouterr()
    assert "run failed: safety stop at t =" in captured.err
    assert summary["healthy"] is False
    ok, _ = rendering_available()
    if ok:
        assert video.stat().st_size > 0
    else:  # the run completes; one line says why there is no video
        assert not video.exists()
        lines = [ln for ln in captured.err.splitlines() if "video skipped" in ln]
        assert len(lines) == 1
