"""Reference paths and trajectories: curvature, speed and heading profiles, built-ins."""

from triswerve.reference.trajectory import Trajectory

__all__ = ["Trajectory"]
