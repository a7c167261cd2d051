"""The tracker role: one narrow method that turns a measured pose into a command."""

from __future__ import annotations

from typing import Protocol

from triswerve.reference.trajectory import Trajectory
from triswerve.types import ControlCommand, Pose, SolveInfo


class Tracker(Protocol):
    """A trajectory-tracking controller (MPC, DMPC, ...).

    ``reset`` is called once before a run; ``compute`` once per control period with the
    index k of the current reference sample and the *measured* pose.  The tracker keeps
    its own memory (last applied control, warm starts) between calls.
    """

    def reset(self, trajectory: Trajectory, initial_pose: Pose) -> None:
        """Start tracking ``trajectory`` from ``initial_pose``."""
        ...

    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        """The command for control period k, and how it was obtained."""
        ...
