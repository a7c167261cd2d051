"""One control period per run: the trajectory's ``dt``, which plants are built for and
checked against; one named default (``triswerve.types.DEFAULT_DT``) everywhere else."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import triswerve
from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.errors import ConfigError
from triswerve.reference.builtin import builtin_trajectory
from triswerve.robot.params import load_robot
from triswerve.sim.factory import make_plant
from triswerve.sim.kinematic import KinematicPlant
from triswerve.tracking import track
from triswerve.types import DEFAULT_DT

PAPER = load_robot("paper")
SRC = Path(triswerve.__file__).parent


def test_a_trajectory_at_another_period_than_the_plant_s_is_refused():
    traj = builtin_trajectory("straight", PAPER, dt=0.02)
    with pytest.raises(ConfigError, match=r"trajectory dt 0\.02 s differs from the plant's "
                                          r"control period 0\.01 s"):
        track(PAPER, traj, controller="mpc", plant=KinematicPlant(PAPER, dt=0.01))


def test_a_plant_instance_is_checked_against_the_period_asked_for():
    with pytest.raises(ConfigError, match=r"plant steps 0\.01 s but the control period is "
                                          r"0\.02 s"):
        make_plant(PAPER, KinematicPlant(PAPER, dt=0.01), dt=0.02)


def test_plant_and_tracker_run_at_the_trajectory_s_period():
    traj = builtin_trajectory("circle", PAPER, dt=0.02)
    tracker = make_tracker(PAPER, TrackerConfig(), "dmpc")
    assert tracker.dt == DEFAULT_DT  # type: ignore[attr-defined]  # until reset
    result = track(PAPER, traj, tracker=tracker, plant="kinematic")
    assert result.healthy
    assert np.allclose(np.diff(result.log.t), 0.02, rtol=0, atol=1e-12)
    assert result.summary["dt_s"] == 0.02
    assert tracker.dt == 0.02  # type: ignore[attr-defined]  # the tracker took the period
    assert result.metrics.lateral_error_max_m < 1e-6  # ideal plant, exact reference


def test_defaults_name_the_one_constant():
    """No function in the package spells a default period as a number."""
    literal: set[str] = set()
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                pos = a.posonlyargs + a.args
                pairs = list(zip(pos[len(pos) - len(a.defaults):], a.defaults, strict=True))
                pairs += [(k, d) for k, d in zip(a.kwonlyargs, a.kw_defaults, strict=True)
                          if d is not None]
                if any(arg.arg == "dt" and isinstance(d, ast.Constant) and d.value is not None
                       for arg, d in pairs):
                    literal.add(rel)
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                if node.target.id == "dt" and isinstance(node.value, ast.Constant):
                    literal.add(rel)  # a dataclass field (ExportSpec.dt)
    assert not literal, sorted(literal)
    assert DEFAULT_DT == 0.01


def test_a_period_of_too_many_substeps_is_refused_not_simulated():
    """A period in ms given as s would make every step run 10^7 substeps."""
    from triswerve.sim.actuated import ActuatedPlant

    with pytest.raises(ConfigError, match=r"plant\.substep: steps of 0\.001 s in the control "
                                          r"period 10000 s: 1e\+07 is more than the limit"):
        ActuatedPlant(PAPER, dt=1e4)
    assert ActuatedPlant(PAPER, dt=10.0).n_substeps == 10_000  # the limit itself is allowed
