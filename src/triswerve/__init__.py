"""triswerve: planning, dynamic-horizon MPC tracking and simulation for swerve robots."""

from triswerve.robot.kinematics import (
    forward_kinematics,
    forward_kinematics_with_residual,
    inverse_kinematics,
)
from triswerve.robot.params import Limits, PhysicalParams, RobotParams, load_robot
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose, SolveInfo

__all__ = [
    "BodyTwist",
    "ControlCommand",
    "Limits",
    "ModuleStates",
    "PhysicalParams",
    "Pose",
    "RobotParams",
    "SolveInfo",
    "forward_kinematics",
    "forward_kinematics_with_residual",
    "inverse_kinematics",
    "load_robot",
]

__version__ = "0.1.0"
