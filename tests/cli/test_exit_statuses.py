"""One exception hierarchy in the library, one table of exit statuses in the CLI.

The statuses are the documented ones (README: 2 bad input, 3 planning failure, 4 a run
that did not complete); library exceptions carry none of them.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import triswerve
from triswerve import errors
from triswerve.cli import main
from triswerve.cli import trajectory as trajectory_command
from triswerve.cli.exits import (
    EXIT_BAD_INPUT,
    EXIT_PLANNING_FAILED,
    EXIT_STATUS,
    EXIT_UNHEALTHY,
    exit_status,
)
from triswerve.errors import ConfigError, TrajectoryError, TriswerveError

DOCUMENTED = {
    "TriswerveError": 2, "ConfigError": 2, "TrajectoryError": 2, "MapError": 2,
    "LogError": 2, "VideoUnavailable": 2, "BuildError": 2,
    "PlanningError": 3, "StartOccupied": 3, "GoalOccupied": 3, "OutsideMap": 3,
    "NoValidPathCouldBeFound": 3, "PlannerTimedOut": 3,
}
"""Every public exception of triswerve.errors -> its exit status (README, docs/maps.md)."""

SRC = Path(triswerve.__file__).parent


def _library_exceptions() -> list[type[TriswerveError]]:
    return [c for _, c in inspect.getmembers(errors, inspect.isclass)
            if issubclass(c, TriswerveError)]


def test_documented_statuses():
    assert (EXIT_BAD_INPUT, EXIT_PLANNING_FAILED, EXIT_UNHEALTHY) == (2, 3, 4)


@pytest.mark.parametrize("cls", _library_exceptions(), ids=lambda c: c.__name__)
def test_each_exception_maps_to_its_documented_status(cls):
    assert exit_status(cls("x")) == DOCUMENTED[cls.__name__]


def test_every_exception_class_is_documented_here():
    assert {c.__name__ for c in _library_exceptions()} == set(DOCUMENTED)


def test_os_errors_and_unknown_errors():
    assert exit_status(FileNotFoundError("nope")) == EXIT_BAD_INPUT
    assert exit_status(ZeroDivisionError()) is None  # a bug: reaches the user as a traceback
    assert exit_status(ValueError("built-in")) is None


def test_table_is_most_specific_first():
    """A row never follows a row of one of its base classes (it would never match)."""
    classes = [cls for cls, _ in EXIT_STATUS]
    for i, later in enumerate(classes):
        for earlier in classes[:i]:
            assert not issubclass(later, earlier), (later, earlier)


def test_library_exceptions_carry_no_exit_code():
    for cls in _library_exceptions():
        assert not hasattr(cls, "exit_code"), cls
    # Nor any exception class defined anywhere else in the package.
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                names = {t.id for n in node.body if isinstance(n, (ast.Assign, ast.AnnAssign))
                         for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
                         if isinstance(t, ast.Name)}
                assert "exit_code" not in names, f"{path}: class {node.name}"


def test_video_and_build_errors_are_the_hierarchy_s():
    from triswerve.analysis.video import VideoUnavailable
    from triswerve.export.native import BuildError

    assert VideoUnavailable is errors.VideoUnavailable
    assert BuildError is errors.BuildError


@pytest.mark.parametrize("cls", _library_exceptions(), ids=lambda c: c.__name__)
def test_main_prints_one_line_and_returns_the_table_s_status(cls, monkeypatch, capsys,
                                                            tmp_path):
    def fail(args):
        raise cls("the reason")

    monkeypatch.setattr(trajectory_command, "run", fail)
    rc = main(["trajectory", "straight", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == DOCUMENTED[cls.__name__]
    assert err == ["triswerve trajectory: error: the reason"]


def test_main_lets_a_bug_through(monkeypatch, tmp_path):
    def fail(args):
        raise ValueError("a bug, not a user's mistake")

    monkeypatch.setattr(trajectory_command, "run", fail)
    with pytest.raises(ValueError, match="a bug"):
        main(["trajectory", "straight", "--out", str(tmp_path / "o")])


# A user's mistakes in Python raise the documented class (still a ValueError).

def _room():
    return triswerve.map_from_dict({"name": "room", "bounds": {"xmin": 0, "xmax": 3,
                                                               "ymin": 0, "ymax": 2}})


def test_unknown_planner_is_a_config_error():
    robot = triswerve.load_robot("paper")
    with pytest.raises(ConfigError, match=r"planner: expected one of .*'SE2'"):
        triswerve.plan(_room(), robot, [0.5, 0.5, 0.0], [2.5, 1.5, 0.0], planner="SE2")
    with pytest.raises(ConfigError, match="method: expected one of"):
        triswerve.FootprintPlanner(_room(), robot, method="astar")
    with pytest.raises(ConfigError, match="start: expected a Pose"):
        triswerve.plan(_room(), robot, [0.5, 0.5], [2.5, 1.5, 0.0])


def test_unknown_plant_is_a_config_error():
    with pytest.raises(ConfigError, match="plant 'MuJoCo': unknown"):
        triswerve.make_plant(triswerve.load_robot("paper"), "MuJoCo")


def test_lattice_and_smoothing_settings_are_config_errors():
    from triswerve.planning.se2_astar import LatticeConfig
    from triswerve.planning.smoothing import SmoothingConfig

    with pytest.raises(ConfigError, match=r"LatticeConfig\.resolution"):
        LatticeConfig(resolution=0.0)
    with pytest.raises(ConfigError, match=r"SmoothingConfig\.tighten_sweeps"):
        SmoothingConfig(tighten_sweeps=-1)


def test_registering_a_plant_twice_is_a_config_error():
    from triswerve.sim.factory import register_plant

    with pytest.raises(ConfigError, match="plant 'kinematic' is already registered"):
        register_plant("kinematic", lambda params, config, *, dt: None)  # type: ignore


def test_malformed_trajectory_is_a_trajectory_error():
    k = 5
    t = np.arange(k) * 0.01
    good = {"t": t, "states": np.zeros((k, 3)), "controls": np.zeros((k, 3)),
            "kappa": np.zeros(k), "s": np.zeros(k), "dt": 0.01}
    triswerve.Trajectory(**good)
    with pytest.raises(TrajectoryError, match=r"Trajectory.states: expected shape \(5, 3\)"):
        triswerve.Trajectory(**{**good, "states": np.zeros((k, 2))})
    for dt in (0.0, -0.01, float("nan"), "0.01"):
        with pytest.raises(TrajectoryError, match=r"Trajectory\.dt"):
            triswerve.Trajectory(**{**good, "dt": dt})
    assert issubclass(TrajectoryError, ValueError)  # callers catching ValueError still do


def test_domain_classes_name_their_own_fields_and_loaders_pass_the_path():
    """A horizon law built in Python (a fit, a user's script) names its own field; the
    TOML path comes from the loader's ``where``."""
    from triswerve.control.config import DmpcConfig
    from triswerve.control.horizon import CurvatureHorizon, FixedHorizon, HorizonLaw

    with pytest.raises(ConfigError, match=r"^HorizonLaw\.b0: expected a number > 0"):
        HorizonLaw(b0=0.0, b1=1.0)
    with pytest.raises(ConfigError, match=r"^FixedHorizon: expected 1 <= nc <= np_ \(3\), got 5"):
        FixedHorizon(3, 5)
    with pytest.raises(ConfigError, match=r"^CurvatureHorizon\.lookahead"):
        CurvatureHorizon(HorizonLaw(b0=0.5, b1=1.0), 0, None)
    with pytest.raises(ConfigError, match=r"^run\.toml: tracker\.dmpc\.b0: expected"):
        DmpcConfig.from_dict({"b0": 0}, "run.toml: tracker.dmpc")


def test_mismatched_module_states_are_a_config_error():
    from triswerve.types import ModuleStates

    with pytest.raises(ConfigError, match=r"ModuleStates: speeds has shape \(3,\), angles \(4,\)"):
        ModuleStates(speeds=np.zeros(3), angles=np.zeros(4))
