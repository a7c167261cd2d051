"""The QP backend registry: names, your own backend by instance or registered name."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from triswerve.control.factory import make_tracker
from triswerve.control.qp import (
    SOLVERS,
    DaqpSolver,
    PiqpSolver,
    QpResult,
    make_solver,
    register_solver,
    solver_names,
)
from triswerve.errors import ConfigError
from triswerve.reference import load_trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray, Pose

PAPER = RobotParams.paper()


class CountingDaqp:
    """A user backend: DAQP that counts its calls."""

    name = "counting"

    def __init__(self) -> None:
        self.inner = DaqpSolver()
        self.calls = 0

    def reset(self) -> None:
        self.inner.reset()

    def solve(self, H: FloatArray, g: FloatArray, A: FloatArray, lower: FloatArray,
              upper: FloatArray) -> QpResult:
        self.calls += 1
        return self.inner.solve(H, g, A, lower, upper)


@pytest.fixture
def registered() -> Iterator[None]:
    register_solver("counting", CountingDaqp)
    yield
    del SOLVERS["counting"]


def test_names_give_fresh_backends_and_instances_pass_through() -> None:
    assert solver_names()[:2] == ("daqp", "piqp")
    a, b = make_solver("daqp"), make_solver("daqp")
    assert isinstance(a, DaqpSolver) and a is not b
    assert isinstance(make_solver("piqp"), PiqpSolver)
    mine = CountingDaqp()
    assert make_solver(mine) is mine
    with pytest.raises(ConfigError, match=r"^solver: expected one of \['daqp', 'piqp'"):
        make_solver("osqp")


def test_a_registered_backend_serves_a_tracker_by_name(registered: None) -> None:
    with pytest.raises(ValueError, match="already registered"):
        register_solver("counting", CountingDaqp)
    tracker = make_tracker(PAPER, None, "dmpc", solver="counting")
    backend = tracker.solver  # type: ignore[attr-defined]
    assert isinstance(backend, CountingDaqp)
    traj = load_trajectory("circle", PAPER)
    tracker.reset(traj, Pose(*traj.states[0]))
    reference = make_tracker(PAPER, None, "dmpc")
    reference.reset(traj, Pose(*traj.states[0]))
    for k in range(5):
        cmd, _ = tracker.compute(k, Pose(*traj.states[k]))
        ref_cmd, _ = reference.compute(k, Pose(*traj.states[k]))
        # The same QPs through the same solver: the same commands.
        np.testing.assert_array_equal(cmd.modules.speeds, ref_cmd.modules.speeds)
    assert backend.calls == 5
