"""A run as the animations draw it: poses over time, module angles and speeds, the
reference; read from a run log CSV (the :class:`~triswerve.sim.runlog.RunLog` layout,
any CSV with at least ``t, x, y, theta``, or a TUM file), and sampled at frame times.

Shared by the top-down animation (:mod:`triswerve.analysis.animate`) and the MuJoCo
replay (:mod:`triswerve.analysis.video`), which therefore do not import each other.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from triswerve.analysis.pose_log import load_pose_log
from triswerve.analysis.tum import is_tum_row, split_fields
from triswerve.errors import LogError
from triswerve.tables import parse_number, read_rows, read_text
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from triswerve.sim.runlog import RunLog


@dataclass(frozen=True)
class RobotTrack:
    """What a replay needs of a run: the robot's poses and its modules over time."""

    t: FloatArray
    """Time of each sample [s], shape (K,), increasing."""
    poses: FloatArray
    """True pose [x, y, theta] in {W} [m, m, rad], shape (K, 3)."""
    module_angles: FloatArray | None = None
    """Actual steering angle of each module in {B} [rad], shape (K, N), or None."""
    module_speeds: FloatArray | None = None
    """Actual wheel ground speed of each module [m/s], shape (K, N), or None."""
    reference: FloatArray | None = None
    """Reference path (x, y) in {W} [m], shape (M, 2), or None."""

    def __post_init__(self) -> None:
        k = self.t.shape[0]
        if self.poses.shape != (k, 3):
            raise LogError(f"RobotTrack.poses: expected shape ({k}, 3), got {self.poses.shape}")
        for name in ("module_angles", "module_speeds"):
            a = getattr(self, name)
            if a is not None and (a.ndim != 2 or a.shape[0] != k):
                raise LogError(f"RobotTrack.{name}: expected shape ({k}, N), got {a.shape}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_modules(self) -> int | None:
        """Number of modules in the log, or None when it has no module columns."""
        return None if self.module_angles is None else int(self.module_angles.shape[1])


def _module_columns(header: Sequence[str], prefix: str) -> list[int]:
    cols = []
    i = 1
    while f"{prefix}_{i}" in header:
        cols.append(header.index(f"{prefix}_{i}"))
        i += 1
    return cols


def load_track(path: str | Path) -> RobotTrack:
    """Read a run log into a :class:`RobotTrack` (columns found by name; commas or
    whitespace between fields, as :mod:`triswerve.tables` reads them).

    Raises
    ------
    LogError
        If the file cannot be read, lacks ``t, x, y, theta``, holds a non-numeric or
        non-finite value in them (naming the line), has fewer than 2 rows or times that
        do not increase.
    """
    path = Path(path)
    text = read_text(path, LogError)
    first = next((ln for ln in text.splitlines()
                  if ln.strip() and not ln.lstrip().startswith("#")), "")
    if is_tum_row(split_fields(first)):
        tum = load_pose_log(path)  # a TUM file: poses only
        return RobotTrack(t=tum.t, poses=tum.poses)
    header, _, body = read_rows(text, str(path), LogError)
    missing = [c for c in ("t", "x", "y", "theta") if c not in header]
    if missing:
        raise LogError(f"{path}: missing column(s) {', '.join(missing)}; expected at least "
                       "t,x,y,theta (a RunLog CSV from 'triswerve track')")
    angle_cols = _module_columns(header, "delta_act") or _module_columns(header, "delta_set")
    speed_cols = _module_columns(header, "v_act") or _module_columns(header, "v_set")
    has_ref = {"x_ref", "y_ref"} <= set(header)
    ref_cols = [header.index("x_ref"), header.index("y_ref")] if has_ref else []
    want = [header.index(c) for c in ("t", "x", "y", "theta")] + angle_cols + speed_cols + ref_cols
    data = np.empty((len(body), len(want)))
    for i, (ln, r) in enumerate(body):
        for j, c in enumerate(want):
            try:
                data[i, j] = parse_number(r[c])
            except (IndexError, ValueError):
                val = r[c] if c < len(r) else "<missing>"
                raise LogError(f"{path}:{ln}: column '{header[c]}': expected a number, "
                               f"got {val!r}") from None
        if not np.all(np.isfinite(data[i, :4])):
            raise LogError(f"{path}:{ln}: t, x, y, theta must be finite, "
                           f"got {data[i, :4].tolist()}")
    if data.shape[0] < 2:
        raise LogError(f"{path}: {data.shape[0]} data row(s); expected at least 2")
    t = data[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        raise LogError(f"{path}:{body[bad[0] + 1][0]}: time {t[bad[0] + 1]:g} s does not "
                       f"increase (previous {t[bad[0]]:g} s)")
    c = 4
    na, ns = len(angle_cols), len(speed_cols)
    angles = data[:, c:c + na] if na else None
    c += na
    speeds = data[:, c:c + ns] if ns and ns == na else None
    c += ns
    ref = data[:, c:c + 2] if ref_cols else None
    return RobotTrack(t=t, poses=data[:, 1:4], module_angles=angles, module_speeds=speeds,
                      reference=ref)


def track_from_runlog(log: RunLog) -> RobotTrack:
    """A :class:`RobotTrack` from an in-memory :class:`~triswerve.sim.runlog.RunLog`."""
    return RobotTrack(
        t=np.asarray(log.t, dtype=np.float64),
        poses=np.asarray(log.true_pose, dtype=np.float64),
        module_angles=np.asarray(log.act_angle, dtype=np.float64),
        module_speeds=np.asarray(log.act_speed, dtype=np.float64),
        reference=np.asarray(log.ref_pose, dtype=np.float64)[:, :2],
    )


def frame_times(t: FloatArray, fps: float, speed: float = 1.0, max_frames: int = 400
                ) -> tuple[FloatArray, float]:
    """Sample times of the frames and the playback speed actually used.

    Playback runs ``speed`` times real time at ``fps`` frames per second; if that makes
    more than ``max_frames`` frames, the speed is raised so the clip keeps the whole run
    in ``max_frames`` (GIFs are held in memory while they are written).
    """
    duration = float(t[-1] - t[0])
    n = max(2, math.floor(duration * fps / speed) + 1)
    if n > max_frames:
        speed = duration * fps / (max_frames - 1)
        n = max_frames
    return t[0] + np.arange(n) * speed / fps, speed


def sample_track(track: RobotTrack, times: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """Poses and module angles at ``times``: the latest log row at or before each time."""
    idx = np.clip(np.searchsorted(track.t, times + 1e-9, side="right") - 1, 0, len(track) - 1)
    angles = None if track.module_angles is None else track.module_angles[idx]
    return track.poses[idx], angles
