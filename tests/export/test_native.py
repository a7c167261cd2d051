"""The exported C step, built with the host gcc, beside the Python tracker.

Shadow mode: both trackers see the same measured poses (the Python tracker drives the
plant), so their commands can be compared period by period; then the C step drives
the plant itself and its tracking accuracy is compared with the Python run's.

Tolerance 1e-4 m/s and 1e-4 rad: the C step computes in float32 (relative resolution
6e-8) on a QP whose Hessian has a condition number of about 1e4, so an increment of a
few cm/s is resolved to ~1e-5; the feedback gain from a pose error to the command is
about 10 1/s, so the float32 pose and reference (1e-6 m at metres) add ~1e-5 m/s.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from triswerve.analysis.metrics import metrics_from_log
from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.export.generator import ExportSpec
from triswerve.export.native import CTracker
from triswerve.reference.builtin import builtin_trajectory
from triswerve.sim.factory import make_plant
from triswerve.sim.runner import run_closed_loop

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="gcc and make are needed to build the C step")
# The fixtures ``paper`` and ``ctracker`` (the default export, built once) are in
# conftest.py.

TOL_SPEED = 1e-4
TOL_ANGLE = 1e-4


class _Shadow:
    """Python tracker drives; the C step computes from the same poses."""

    def __init__(self, py, c) -> None:
        self.py, self.c = py, c
        self.rows: list[tuple] = []

    def reset(self, traj, pose) -> None:
        self.py.reset(traj, pose)
        self.c.reset(traj, pose)

    def compute(self, k, pose):
        a, ia = self.py.compute(k, pose)
        b, ib = self.c.compute(k, pose)
        self.rows.append((ia.horizon, ib.horizon, ia.status, ib.status,
                          a.modules.speeds, b.modules.speeds,
                          a.modules.angles, b.modules.angles))
        return a, ia


@pytest.mark.parametrize("plant_name, traj_name, offset", [
    ("kinematic", "figure-eight", (0.05, -0.05, 0.1)),
    ("actuated", "figure-eight", (0.05, -0.05, 0.1)),
    ("actuated", "complex", (0.0, 0.0, 0.0)),
    # From this start the hard QP is infeasible once: the softened QP's path.
    ("actuated", "circle", (0.05, -0.05, 0.1)),
])
def test_commands_equal_python(paper, ctracker, plant_name, traj_name, offset) -> None:
    traj = builtin_trajectory(traj_name, paper)
    sh = _Shadow(make_tracker(paper, TrackerConfig(), "dmpc"), ctracker)
    run_closed_loop(make_plant(paper, plant_name, dt=traj.dt), sh, traj, seed=0,
                    initial_offset=offset)
    assert len(sh.rows) == len(traj)
    np_py = [r[0] for r in sh.rows]
    np_c = [r[1] for r in sh.rows]
    assert np_py == np_c  # the same horizon sequence
    if traj_name != "circle":  # constant curvature: one horizon
        assert len(set(np_c)) >= 3  # the law did vary the horizon
    # The Python tracker calls a solved softened QP "optimal" too.
    assert [r[2] for r in sh.rows] == [("optimal" if r[3] == "soft" else r[3])
                                       for r in sh.rows]
    if traj_name == "circle":
        assert any(r[3] == "soft" for r in sh.rows)
    dv = max(float(np.max(np.abs(r[4] - r[5]))) for r in sh.rows)
    da = max(float(np.max(np.abs(r[6] - r[7]))) for r in sh.rows)
    assert dv <= TOL_SPEED
    assert da <= TOL_ANGLE
    assert 0 < ctracker.arena_peak <= ctracker.arena_bytes


@pytest.mark.parametrize("plant_name", ["kinematic", "actuated"])
def test_tracking_accuracy_equals_python(paper, ctracker, plant_name) -> None:
    traj = builtin_trajectory("figure-eight", paper)
    out = {}
    for name, tracker in (("py", make_tracker(paper, TrackerConfig(), "dmpc")),
                          ("c", ctracker)):
        log = run_closed_loop(make_plant(paper, plant_name, dt=traj.dt), tracker, traj,
                              seed=0, initial_offset=(0.05, -0.05, 0.1))
        out[name] = (metrics_from_log(log, traj), log)
    mp, mc = out["py"][0], out["c"][0]
    # Own closed loops: the runs separate only by float round-off fed back.
    for name in ("lateral_error_max_m", "lateral_error_rmse_m", "final_position_error_m"):
        a, b = getattr(mc, name), getattr(mp, name)
        assert abs(a - b) <= 1e-5 + 1e-3 * abs(b), name
    pos = np.abs(out["c"][1].true_pose[:, :2] - out["py"][1].true_pose[:, :2]).max()
    assert pos <= 1e-4


def test_export_writes_a_complete_library(paper, tmp_path: Path) -> None:
    from triswerve.export import export_c

    files = export_c(ExportSpec(paper, TrackerConfig()), tmp_path)
    names = {f.relative_to(tmp_path).as_posix() for f in files}
    for need in ("tsw_step.h", "tsw_step.c", "tsw_config.h", "Makefile", "README.md",
                 "daqp/LICENSE", "daqp/src/daqp.c", "daqp/include/api.h"):
        assert need in names
    assert "MIT License" in (tmp_path / "daqp" / "LICENSE").read_text()
    assert "#define TSW_NP_MAX 15" in (tmp_path / "tsw_config.h").read_text()


def test_horizon_thresholds_reproduce_the_law(paper) -> None:
    from triswerve.control.dmpc import horizon_law
    from triswerve.export.generator import kappa_thresholds

    law = horizon_law(TrackerConfig().dmpc)
    th = kappa_thresholds(law)
    kap = np.linspace(0.0, 5.0, 20001)
    mine = law.np_min + np.array([np.sum(k >= np.array(th)) for k in kap])
    assert np.array_equal(mine, law.horizon(kap))


def test_non_finite_pose_takes_the_same_fallback(paper, ctracker) -> None:
    """A NaN pose: both skip the QP and apply the last plan's next increment."""
    from triswerve.types import Pose

    traj = builtin_trajectory("figure-eight", paper)
    sh = _Shadow(make_tracker(paper, TrackerConfig(), "dmpc"), ctracker)

    class _Drop(_Shadow):
        def compute(self, k, pose):
            if k in (100, 101, 300):
                pose = Pose(float("nan"), float("nan"), float("nan"))
            return sh.compute(k, pose)

        def reset(self, traj, pose) -> None:
            sh.reset(traj, pose)

    run_closed_loop(make_plant(paper, "kinematic", dt=traj.dt), _Drop(None, None), traj,
                    seed=0, initial_offset=(0.05, -0.05, 0.1))
    for k in (100, 101, 300):
        assert sh.rows[k][2] == "fallback_shifted"
        assert sh.rows[k][3] == "bad_pose"
    dv = max(float(np.max(np.abs(r[4] - r[5]))) for r in sh.rows)
    da = max(float(np.max(np.abs(r[6] - r[7]))) for r in sh.rows)
    assert dv <= TOL_SPEED and da <= TOL_ANGLE


def test_fixed_horizon_export_equals_python(paper, tmp_path: Path) -> None:
    """The fixed-horizon MPC (Np = 10, Nc = 5: the tracker config's defaults)."""
    cfg = TrackerConfig()
    ct = CTracker(ExportSpec(paper, cfg, controller="mpc"), tmp_path / "mpc")
    traj = builtin_trajectory("figure-eight", paper)
    sh = _Shadow(make_tracker(paper, cfg, "mpc"), ct)
    run_closed_loop(make_plant(paper, "kinematic", dt=traj.dt), sh, traj, seed=0,
                    initial_offset=(0.05, -0.05, 0.1))
    assert {r[1] for r in sh.rows} == {10}
    assert [r[0] for r in sh.rows] == [r[1] for r in sh.rows]
    dv = max(float(np.max(np.abs(r[4] - r[5]))) for r in sh.rows)
    da = max(float(np.max(np.abs(r[6] - r[7]))) for r in sh.rows)
    assert dv <= TOL_SPEED and da <= TOL_ANGLE
