"""Closed loop with the real trackers (MPC / DMPC, body and module models) on the
actuated plant: constraints hold under noise, lag and latency, and the module model
tracks the figure-eight.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from triswerve.analysis.metrics import metrics_from_log
from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.reference import load_trajectory
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import load_robot
from triswerve.sim.actuated import ActuatedPlant
from triswerve.sim.config import PlantConfig
from triswerve.sim.runner import run_closed_loop
from triswerve.types import ControlCommand, Pose, SolveInfo

PAPER = load_robot("paper")
_TRAJ: dict[str, Trajectory] = {}


def trajectory(name: str) -> Trajectory:
    if name not in _TRAJ:
        _TRAJ[name] = load_trajectory(name, PAPER)
    return _TRAJ[name]


class Recorder:
    """Wraps a tracker and records, after each step, the control it applied (in its own
    model's coordinates) and the reference control of that step."""

    def __init__(self, tracker: object) -> None:
        self.tracker = tracker
        self.applied: list[np.ndarray] = []
        self.ref: list[np.ndarray] = []

    def reset(self, trajectory: Trajectory, initial_pose: Pose) -> None:
        self.tracker.reset(trajectory, initial_pose)  # type: ignore[attr-defined]
        self.u0 = self.tracker.last_control.copy()  # type: ignore[attr-defined]
        self.applied, self.ref, self.increments = [], [], []

    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        prev = self.tracker.last_control.copy()  # type: ignore[attr-defined]
        out = self.tracker.compute(k, pose)  # type: ignore[attr-defined]
        u = self.tracker.last_control.copy()  # type: ignore[attr-defined]
        self.applied.append(u)
        # The change as the tracker's increment bounds measure it (for the body model
        # in the world frame, which turns between periods).
        self.increments.append(self.tracker.applied_increment(u, prev))  # type: ignore
        ref = self.tracker.reference.controls  # type: ignore[attr-defined]
        self.ref.append(ref[min(k, len(ref) - 1)].copy())
        return out


def run(controller: str, model: str, seed: int, offset=(0.0, 0.0, 0.0),
        traj: str = "figure-eight", increments: str = "total") -> tuple[Recorder, object]:
    cfg = TrackerConfig.from_dict({"increments": increments})
    rec = Recorder(make_tracker(PAPER, cfg, controller, model=model))
    log = run_closed_loop(ActuatedPlant(PAPER, PlantConfig()), rec, trajectory(traj),
                          seed=seed, initial_offset=offset)
    return rec, log


TOL = 1e-9  # QP / clipping round-off allowed on a bound [control units]


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Start offsets of at least 2 cm sideways: with the reference's headroom
# (limits.reference_fraction) a run started on the reference may never need the
# full vy increment, and the activity check below would fail for want of excitation.
@given(seed=st.integers(0, 2**31 - 1),
       dy=st.floats(0.02, 0.05) | st.floats(-0.05, -0.02),
       dth=st.floats(-0.1, 0.1))
@example(seed=2121753, dy=0.03125, dth=0.0625)  # one module's steering peaks at 98 %
@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("controller", ["mpc", "dmpc"])
def test_applied_controls_respect_bounds_under_noise_lag_latency(controller, model, seed,
                                                                 dy, dth):
    rec, log = run(controller, model, seed, (0.0, dy, dth))
    tr = rec.tracker
    u = np.array(rec.applied)
    lo, hi = tr.model.lower, tr.model.upper  # type: ignore[attr-defined]
    bound = tr.increment_bounds()  # type: ignore[attr-defined]
    assert np.all(u >= lo - TOL) and np.all(u <= hi + TOL)
    # Total-increment semantics: the applied control never changes by more than its
    # bound in one period, from the first step (the robot starts at rest) on.
    du = np.array(rec.increments)
    assert np.all(np.abs(du) <= bound + TOL), np.abs(du).max(0) - bound
    # Not vacuous: on this reference with noise and lag the bounds are active (measured:
    # 1-57 % of the steps per control component), and every component comes close to
    # its bound (a drawn start offset once left one module's steering at 98 % of it).
    if model == "module":
        # The wheels' own bounds are wide of the body's acceleration limit, which the
        # QP's rows hold: not vacuous when those rows bind (measured: most steps).
        assert np.mean(log.active > 0) > 0.1
        return
    assert np.any(np.abs(du) >= bound * (1 - 1e-6))
    if model == "body":
        # The body's acceleration is a norm limit (a 16-gon, inscribed in the box's
        # circle): its translation and the yaw come close to their bounds.
        trans = np.hypot(du[:, 0], du[:, 1]).max()
        assert trans >= 0.9 * bound[0] and np.abs(du[:, 2]).max() >= 0.9 * bound[2]
        assert np.all(np.hypot(du[:, 0], du[:, 1]) <= bound[0] + TOL)
    else:
        assert np.all(np.abs(du).max(axis=0) >= 0.9 * bound)
    assert np.all(np.isfinite(log.cmd_twist))


@pytest.mark.parametrize("model", ["body", "module"])
def test_error_increment_semantics_bound_the_error_control(model):
    rec, _ = run("dmpc", model, seed=11, offset=(0.0, 0.03, 0.0), increments="error")
    bound = rec.tracker.increment_bounds()  # type: ignore[attr-defined]
    u, ur = np.array(rec.applied), np.array(rec.ref)
    ue = u - ur
    ue0 = rec.u0 - ur[0]
    due = np.diff(np.vstack([ue0, ue]), axis=0)
    assert np.all(np.abs(due) <= bound + TOL)


def test_module_model_tracks_figure_eight_on_actuated_plant():
    # Measured over seeds 0-5 with the defaults (20 ms steering / 10 ms drive lag, one
    # period latency, 0.5 mm / 1 mrad pose noise; limit rows in the QP, s = (10, 3)):
    # lateral max 1.0-1.4 mm, RMSE 0.52-0.58 mm, heading max 0.54-0.56 deg, and the robot
    # ends 11.8-12.0 mm behind the reference's last point (the along-track lag of the
    # ~30-40 ms of lag + latency the tracker does not model).  Bounds: a margin over the
    # worst seed.
    metrics = []
    for seed in (0, 1, 2):
        _, log = run("dmpc", "module", seed)
        metrics.append(metrics_from_log(log, trajectory("figure-eight")))
    for m in metrics:
        assert m.lateral_error_max_m < 0.004
        assert m.lateral_error_rmse_m < 0.001
        assert m.heading_error_max_deg < 1.0
        assert m.final_position_error_m < 0.015
        assert m.solver_failures == 0
