"""Hypothesis-driven mutation of every loader's input (robot, map, run config,
trajectory CSV, pose log): each mutated input is either refused with a TriswerveError
(no other exception: no traceback at the CLI), within 10 s, or accepted with every value
finite and in range; certain nonsense (a non-finite value, a string or bool for a
number, an unknown key, an underscore number) is never accepted."""

from __future__ import annotations

import dataclasses
import sys
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from triswerve.analysis.pose_log import load_pose_log
from triswerve.config import RunConfig
from triswerve.errors import TriswerveError
from triswerve.planning.maps import map_from_dict
from triswerve.reference.checks import headroom_excess, sample_usage
from triswerve.reference.csv_io import load_trajectory_csv
from triswerve.robot.params import RobotParams, robot_from_dict

sys.path.insert(0, str(Path(__file__).parent / "cli"))
from mutations import mutate_document, mutate_table

PAPER = RobotParams.paper()
DATA = resources.files("triswerve.data")
ROBOT_DOC = tomllib.loads(DATA.joinpath("robots/paper.toml").read_text())
MAP_DOC = tomllib.loads(DATA.joinpath("maps/doorway.toml").read_text())
CONFIG_DOC = tomllib.loads((Path(__file__).parents[1] / "examples/run.toml").read_text())
PATH_CSV = "x,y,theta\n" + "".join(f"{0.1 * i:.2f},{0.2 * np.sin(0.3 * i):.4f},{0.01 * i:.2f}\n"
                                   for i in range(12))
TIMED_CSV = "t,x,y,theta\n" + "".join(f"{0.1 * i:.1f},{0.02 * i:.3f},0,0\n" for i in range(12))
LOG_CSV = TIMED_CSV
SETTINGS = settings(max_examples=40, deadline=10_000,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def non_finite(obj: object, where: str = "") -> str | None:
    """The path of the first NaN (or -inf) in an accepted object, or None.  +inf is a
    documented value of a few settings ("no limit")."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            bad = non_finite(getattr(obj, f.name), f"{where}.{f.name}")
            if bad:
                return bad
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            bad = non_finite(v, f"{where}[{i}]")
            if bad:
                return bad
    elif isinstance(obj, (float, np.ndarray)) and not isinstance(obj, bool):
        a = np.asarray(obj, dtype=float)
        if np.any(np.isnan(a)) or np.any(a == -np.inf):
            return where
    return None


def _check(load, nonsense: bool, what: str):
    try:
        obj = load()
    except TriswerveError:
        return None
    assert not nonsense, f"accepted: {what}"
    assert non_finite(obj) is None, f"{what}: non-finite {non_finite(obj)}"
    return obj


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_robot_mutations(seed):
    doc, what, nonsense = mutate_document(ROBOT_DOC, np.random.default_rng(seed))
    robot = _check(lambda: robot_from_dict(doc, "r.toml"), nonsense, what)
    if robot is not None:
        assert np.all(np.isfinite(robot.footprint)) and robot.wheel_radius > 0


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_map_mutations(seed):
    doc, what, nonsense = mutate_document(MAP_DOC, np.random.default_rng(seed))
    m = _check(lambda: map_from_dict(doc, "m.toml"), nonsense, what)
    if m is not None:
        assert all(abs(b) <= 1e4 for b in m.bounds)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_run_config_mutations(seed):
    doc, what, nonsense = mutate_document(CONFIG_DOC, np.random.default_rng(seed))
    _check(lambda: RunConfig.from_dict(doc, "c.toml"), nonsense, what)


@pytest.mark.parametrize("base", [PATH_CSV, TIMED_CSV], ids=["path", "timed"])
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_trajectory_csv_mutations(tmp_path, base, seed):
    text, what, nonsense = mutate_table(base, np.random.default_rng(seed))
    f = tmp_path / "p.csv"
    f.write_text(text)
    traj = _check(lambda: load_trajectory_csv(f, PAPER), nonsense, what)
    if traj is None:
        return
    if base is TIMED_CSV:  # the user's times: within the limits themselves
        assert max(float(np.max(v)) for v in sample_usage(PAPER, traj).values()) <= 1.011
    else:  # a path: within the headroom the profile promises
        assert float(np.max(headroom_excess(PAPER, traj))) <= 1.011


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_pose_log_mutations(tmp_path, seed):
    text, what, nonsense = mutate_table(LOG_CSV, np.random.default_rng(seed))
    f = tmp_path / "l.csv"
    f.write_text(text.replace(",", " "))
    log = _check(lambda: load_pose_log(f), nonsense, what)
    if log is not None:
        assert np.all(np.diff(log.t) > 0) and np.all(np.isfinite(log.poses))
