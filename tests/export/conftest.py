"""One host build of the default export, shared by the tests of this folder."""

from __future__ import annotations

import shutil

import pytest

from triswerve.control.config import TrackerConfig
from triswerve.export.generator import ExportSpec
from triswerve.export.native import CTracker
from triswerve.robot.params import RobotParams, load_robot

HAVE_GCC = shutil.which("gcc") is not None and shutil.which("make") is not None


@pytest.fixture(scope="session")
def paper() -> RobotParams:
    return load_robot("paper")


@pytest.fixture(scope="session")
def ctracker(paper: RobotParams, tmp_path_factory: pytest.TempPathFactory) -> CTracker:
    """The default export (DMPC, Np 5..15, Nc 5) built with the host gcc."""
    if not HAVE_GCC:
        pytest.skip("gcc and make are needed to build the C step")
    return CTracker(ExportSpec(paper, TrackerConfig()), tmp_path_factory.mktemp("c") / "lib")
