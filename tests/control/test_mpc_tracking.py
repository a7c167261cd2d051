"""Closed-loop tracking with a perfect kinematic model (exact SE(2) integration)."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin, run_loop

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, ModuleStates, Pose

PAPER = RobotParams.paper()
# The built-ins run at the robot's own speed limit (1.5 m/s), where an along-track lag can
# never be made up; 1.0 m/s leaves the controller room to catch up.
TRAJ = {name: builtin(name, speed=1.0) for name in ("straight", "circle")}


@pytest.mark.parametrize("name", ["straight", "circle"])
@pytest.mark.parametrize("controller", ["mpc", "dmpc"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_converges_from_offset(name: str, controller: str, sign: float) -> None:
    traj = TRAJ[name]
    off = sign * np.array([0.1, 0.1, np.radians(10.0)])
    tracker = make_tracker(PAPER, TrackerConfig(), controller)
    poses, _, infos = run_loop(tracker, traj, Pose.from_array(traj.states[0] + off), steps=290)
    err = poses - traj.states[: len(poses)]
    # From t = 2.3 s on (measured: 1.16 mm at 2.0 s on the straight with DMPC, whose
    # 14 cm start error is shown to the QP capped at 10 cm, TrackerConfig.error_cap).
    after = slice(230, None)
    assert np.max(np.abs(err[after, :2])) < 1e-3
    assert np.degrees(np.max(np.abs(err[after, 2]))) < 0.05
    assert all(i.status == "optimal" for i in infos)


@pytest.mark.parametrize("name", ["straight", "circle"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_module_model_converges_from_offset(name: str, sign: float) -> None:
    traj = TRAJ[name]
    off = sign * np.array([0.1, 0.1, np.radians(10.0)])
    tracker = make_tracker(PAPER, TrackerConfig(model="module"), "mpc")
    poses, _, _ = run_loop(tracker, traj, Pose.from_array(traj.states[0] + off), steps=300)
    err = poses - traj.states[: len(poses)]
    # From t = 2.5 s on (measured: 1.95 mm along the track at 2.0 s, 0.34 mm at 2.5 s:
    # the damped weights s = (10, 3) and the acceleration rows' margin close a lag
    # slower than the former (3, 0.01), which did not converge from larger offsets).
    assert np.max(np.abs(err[250:, :2])) < 1e-3
    assert np.degrees(np.max(np.abs(err[250:, 2]))) < 0.05


def start_state(tracker, traj) -> dict:
    """reset() keywords that put the robot's controls on the reference's first ones."""
    if tracker.model.name == "body":
        return {"initial_twist": BodyTwist.from_array(traj.controls[0])}
    u0 = tracker.model.reference_controls(traj)[0]
    n = PAPER.n_modules
    return {"initial_modules": ModuleStates(u0[:n], u0[n:])}


@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("increments", ["total", "error"])
@pytest.mark.parametrize("linearisation", ["reference", "frozen"])
def test_perfect_model_on_reference_stays_on_it(model: str, increments: str,
                                                linearisation: str) -> None:
    traj = builtin("figure-eight")  # full speed, curvature up to 3 1/m
    for np_ in (5, 15):
        cfg = TrackerConfig(model=model, increments=increments, linearisation=linearisation)
        tracker = make_tracker(PAPER, cfg, "mpc", horizon=np_)
        # On the reference: its first pose and already moving as it asks.
        poses, _, infos = run_loop(tracker, traj, Pose.from_array(traj.states[0]),
                                   initial=start_state(tracker, traj))
        err = poses - traj.states
        # The module model re-derives its reference's wheel commands from the reference
        # twists every period (inverse kinematics from the wheels' present angles),
        # and meets the reference's own accelerations with its exact-acceleration guard:
        # measured up to 1.5e-6 m and 1.3e-5 rad over the run (Np = 15), micrometres,
        # against round-off for the body model.
        tol = 1e-4 if model == "module" else 1e-9
        assert np.max(np.abs(err[:, :2])) < tol
        assert np.max(np.abs(err[:, 2])) < tol
        assert all(i.status == "optimal" for i in infos)


@pytest.mark.parametrize("model", ["body", "module"])
def test_wrapped_heading_measurements_give_the_same_run(model: str) -> None:
    traj = builtin("circle")  # the reference heading runs continuously from 0 to 2 pi
    assert traj.states[-1, 2] > 6.0
    runs = []
    for wrap in (False, True):
        tracker = make_tracker(PAPER, TrackerConfig(model=model), "mpc")
        start = Pose.from_array(traj.states[0] + [0.02, -0.01, 0.05])
        poses, _, _ = run_loop(tracker, traj, start, noise=1e-4, seed=2, wrap_heading=wrap)
        runs.append(poses)
    np.testing.assert_allclose(runs[1], runs[0], atol=1e-9, rtol=0)
