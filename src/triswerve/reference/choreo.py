"""Choreo trajectories (``.traj``, the swerve planner of SleipnirGroup/Choreo) as references.

A Choreo file is JSON; the 2025 format (``"version": 1`` or later) holds the samples in
``trajectory.samples``, each with ``t`` [s], ``x``, ``y`` [m], ``heading`` [rad] and the
field-relative velocities ``vx``, ``vy`` [m/s] and ``omega`` [rad/s] (plus accelerations
and module forces, unused here).  The older format (2024, ``"samples"`` at the top level
with ``timestamp``, ``velocityX``, ``velocityY``, ``angularVelocity``) reads too.

Field-relative is triswerve's world frame {W}; the samples are joined by cubic Hermite
segments matching Choreo's poses *and* velocities, resampled every ``dt``, and the body
twists come from the resampled poses (:func:`~triswerve.reference.csv_io.
trajectory_from_samples`).  The result is checked against the robot's limits with
:func:`~triswerve.reference.checks.limit_usage`: a Choreo trajectory is planned for the
robot configured in Choreo, and one that asks more of this robot is refused, naming what
it exceeds and by how much.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from triswerve.errors import TrajectoryError
from triswerve.reference.checks import limit_usage
from triswerve.reference.csv_io import trajectory_from_samples
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT

LIMIT_TOLERANCE = 1e-6
"""Usage above 1 + this (of any limit) refuses the trajectory (rounding is not excess)."""

_FIELDS = {  # ours: (2025 name, 2024 name)
    "t": ("t", "timestamp"), "x": ("x", "x"), "y": ("y", "y"),
    "heading": ("heading", "heading"), "vx": ("vx", "velocityX"),
    "vy": ("vy", "velocityY"), "omega": ("omega", "angularVelocity"),
}


def _samples(doc: dict[str, Any], path: Path) -> tuple[list[Any], int]:
    """The sample list and which format's names it uses (0: 2025, 1: 2024)."""
    for key in ("trajectory", "traj"):  # "traj" in 2025 betas
        block = doc.get(key)
        if isinstance(block, dict) and "samples" in block:
            return block["samples"], 0
    if "samples" in doc:
        return doc["samples"], 1
    raise TrajectoryError(f"{path}: no samples; expected a Choreo .traj with "
                          "trajectory.samples (or samples, the 2024 format)")


def read_choreo(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (R,) [s], field-relative poses (R, 3) and their rates (R, 3) of a ``.traj``.

    Raises
    ------
    TrajectoryError
        Unreadable or non-JSON file, no samples (or fewer than 2), a missing or
        non-finite field (naming the sample), times that do not increase, a
        differential-drive (``sampleType`` other than Swerve) trajectory.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise TrajectoryError(f"{p}: cannot read: {e}") from None
    except json.JSONDecodeError as e:
        raise TrajectoryError(f"{p}: invalid JSON: line {e.lineno}: {e.msg}") from None
    if not isinstance(doc, dict):
        raise TrajectoryError(f"{p}: expected a JSON object (a Choreo .traj)")
    kind = (doc.get("trajectory") or {}).get("sampleType") if isinstance(
        doc.get("trajectory"), dict) else None
    if kind not in (None, "Swerve"):
        raise TrajectoryError(f"{p}: sampleType is {kind}; expected Swerve (a holonomic "
                              "trajectory)")
    samples, fmt = _samples(doc, p)
    if not isinstance(samples, list) or len(samples) < 2:
        raise TrajectoryError(f"{p}: expected at least 2 samples, got "
                              f"{len(samples) if isinstance(samples, list) else samples!r}")
    rows = np.empty((len(samples), len(_FIELDS)))
    for i, s in enumerate(samples):
        for j, names in enumerate(_FIELDS.values()):
            name = names[fmt]
            v = s.get(name) if isinstance(s, dict) else None
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise TrajectoryError(f"{p}: sample {i}: field '{name}': expected a finite "
                                      f"number, got {v!r}")
            rows[i, j] = v
    t = rows[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise TrajectoryError(f"{p}: sample {i}: time {t[i]:g} s does not increase "
                              f"(previous {t[i - 1]:g} s)")
    return t, rows[:, 1:4], rows[:, 4:7]


def load_choreo(path: str | Path, params: RobotParams, *, dt: float = DEFAULT_DT) -> Trajectory:
    """A Choreo ``.traj`` as a reference for ``params``'s robot (see the module docstring).

    Raises
    ------
    TrajectoryError
        As :func:`read_choreo`, or when the trajectory exceeds one of the robot's limits
        (listing each exceeded limit as a multiple of it).
    """
    t, poses, rates = read_choreo(path)
    traj = trajectory_from_samples(t, poses, dt=dt, name=str(path), rates=rates)
    usage = limit_usage(params, traj)
    over = {k: v for k, v in usage.items() if v > 1.0 + LIMIT_TOLERANCE}
    if over:
        listing = ", ".join(f"{k} {v:.2f}x" for k, v in sorted(over.items(), key=lambda i: -i[1]))
        raise TrajectoryError(f"{path}: exceeds robot '{params.name}''s limits ({listing} the "
                              "limit); plan it in Choreo for this robot or pass the robot "
                              "it was planned for with --robot")
    return traj
