"""triswerve: planning, dynamic-horizon MPC tracking and simulation for swerve robots.

The front door: what most scripts need is importable from here::

    import triswerve as ts

    robot = ts.load_robot("paper")                     # or a robot TOML file
    world = ts.load_map("paper")                       # a map TOML file, or a map.yaml grid
    path = ts.FootprintPlanner(world, robot).plan((0, 0, 0), (0, 3, 0))
    run = ts.track(robot, path.to_trajectory(robot), plant="actuated")
    print(run.healthy, run.metrics.lateral_error_max_m, path.min_clearance_m)

Everything else lives in the subpackages (``triswerve.control``, ``triswerve.planning``,
``triswerve.reference``, ``triswerve.sim``, ``triswerve.analysis``).  The names below that
pull in heavy modules (the planners, the plants, matplotlib) are loaded on first use, so
``import triswerve`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from triswerve.robot.kinematics import (
    forward_kinematics,
    forward_kinematics_with_residual,
    inverse_kinematics,
)
from triswerve.robot.params import (
    Limits,
    PhysicalParams,
    RobotParams,
    load_robot,
    robot_from_dict,
)
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose, SolveInfo

_LAZY = {
    # maps and planning
    "Map": "triswerve.planning.maps",
    "load_map": "triswerve.planning.maps",
    "map_from_dict": "triswerve.planning.maps",
    "FootprintPlanner": "triswerve.planning.planner",
    "Planner": "triswerve.planning.planner",
    "plan": "triswerve.planning.planner",
    "PlannedPath": "triswerve.planning.planner",
    # references
    "Trajectory": "triswerve.reference.trajectory",
    "load_trajectory": "triswerve.reference.load",
    "trajectory_from_path": "triswerve.reference.parametrise",
    # tracking and simulation
    "TrackerConfig": "triswerve.control.config",
    "make_tracker": "triswerve.control.factory",
    "RunConfig": "triswerve.config",
    "load_run_config": "triswerve.config",
    "PlantConfig": "triswerve.sim.config",
    "make_plant": "triswerve.sim.factory",
    "run_closed_loop": "triswerve.sim.runner",
    "RunLog": "triswerve.sim.runlog",
    "track": "triswerve.tracking",
    "TrackResult": "triswerve.tracking",
    "navigate": "triswerve.navigate",
    "NavigationResult": "triswerve.navigate",
    # measuring
    "TrackingMetrics": "triswerve.analysis.metrics",
    "metrics_from_log": "triswerve.analysis.metrics",
    "evaluate_log": "triswerve.analysis.evaluate",
    "load_pose_log": "triswerve.analysis.pose_log",
    # errors
    "TriswerveError": "triswerve.errors",
}

if TYPE_CHECKING:
    from triswerve.analysis.evaluate import evaluate_log
    from triswerve.analysis.metrics import TrackingMetrics, metrics_from_log
    from triswerve.analysis.pose_log import load_pose_log
    from triswerve.config import RunConfig, load_run_config
    from triswerve.control.config import TrackerConfig
    from triswerve.control.factory import make_tracker
    from triswerve.errors import TriswerveError
    from triswerve.navigate import NavigationResult, navigate
    from triswerve.planning.maps import Map, load_map, map_from_dict
    from triswerve.planning.planner import FootprintPlanner, PlannedPath, Planner, plan
    from triswerve.reference.load import load_trajectory
    from triswerve.reference.parametrise import trajectory_from_path
    from triswerve.reference.trajectory import Trajectory
    from triswerve.sim.config import PlantConfig
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runlog import RunLog
    from triswerve.sim.runner import run_closed_loop
    from triswerve.tracking import TrackResult, track


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'triswerve' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # loaded once
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "BodyTwist",
    "ControlCommand",
    "FootprintPlanner",
    "Limits",
    "Map",
    "ModuleStates",
    "NavigationResult",
    "PhysicalParams",
    "PlannedPath",
    "Planner",
    "PlantConfig",
    "Pose",
    "RobotParams",
    "RunConfig",
    "RunLog",
    "SolveInfo",
    "TrackResult",
    "TrackerConfig",
    "TrackingMetrics",
    "Trajectory",
    "TriswerveError",
    "evaluate_log",
    "forward_kinematics",
    "forward_kinematics_with_residual",
    "inverse_kinematics",
    "load_map",
    "load_pose_log",
    "load_robot",
    "load_run_config",
    "load_trajectory",
    "make_plant",
    "make_tracker",
    "map_from_dict",
    "metrics_from_log",
    "navigate",
    "plan",
    "robot_from_dict",
    "run_closed_loop",
    "track",
    "trajectory_from_path",
]

__version__ = "0.1.0"
