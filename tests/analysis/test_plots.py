"""The tracking figure is written (atomically) and closes its figure."""

from __future__ import annotations

import math

import numpy as np

from triswerve.analysis.plots import plot_tracking
from triswerve.geometry import se2_log_step
from triswerve.reference.trajectory import Trajectory
from triswerve.sim.runlog import RunLog


def synthetic(n: int = 300) -> tuple[RunLog, Trajectory]:
    a = np.linspace(0, math.pi, n)
    states = np.stack([np.sin(a), 1 - np.cos(a), a], 1)
    controls = np.zeros_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], 0.01)
    t = np.arange(n) * 0.01
    traj = Trajectory(t=t, states=states, controls=controls, kappa=np.ones(n),
                      s=a.copy(), dt=0.01, name="arc")
    true = states + np.array([0.0, 0.01, 0.005]) * np.sin(7 * a)[:, None]
    z3, zn = np.zeros((n, 3)), np.zeros((n, 3))
    log = RunLog(t=t, true_pose=true, meas_pose=true, pose_valid=np.ones(n), ref_pose=states,
                 ref_twist=controls, kappa_ref=np.ones(n), cmd_twist=controls, true_twist=z3,
                 set_speed=zn, set_angle=zn, act_speed=zn, act_angle=zn,
                 fk_residual=np.zeros(n), horizon=5 + (np.arange(n) // 50) % 3 * 5,
                 control_horizon=np.full(n, 5), compute_us=np.full(n, 50.0),
                 call_us=np.full(n, 60.0), status=["optimal"] * n)
    return log, traj


def test_plot_tracking_writes_png(tmp_path):
    import matplotlib.pyplot as plt

    log, traj = synthetic()
    out = plot_tracking(log, traj, tmp_path / "sub" / "tracking.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert plt.get_fignums() == []
    assert [p.name for p in out.parent.iterdir()] == ["tracking.png"]  # no temp files left


def test_events_are_fault_onsets_and_the_safety_stop(tmp_path):
    from triswerve.analysis.plots import run_events
    from triswerve.sim.faults import FaultConfig

    faults = FaultConfig.from_cli(["stuck_module:start=1.2", "low_friction"]).faults
    events = run_events(faults, 2.5)
    assert events == [(1.2, "stuck_module onset"), (2.5, "safety stop")]
    assert run_events((), None) == []
    log, traj = synthetic()
    out = plot_tracking(log, traj, tmp_path / "tracking.png", events=events)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
