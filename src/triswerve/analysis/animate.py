"""A top-down animation of a run: footprint, module steering angles, path and reference.

The input is a run log CSV: the :class:`~triswerve.sim.runlog.RunLog` layout (columns
``t, x, y, theta``, ``x_ref, y_ref`` and ``delta_act_1..N`` / ``v_act_1..N``), any CSV
with at least ``t, x, y, theta``, or a TUM file (``t x y z qx qy qz qw``, poses only);
columns are found by name, so a minimal log works and extra columns are ignored.  Frames
are drawn with matplotlib (Agg) and written as GIF (Pillow) or MP4 (imageio-ffmpeg, when
installed) by :func:`triswerve.analysis.video.write_frames`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from triswerve.analysis.robot_track import (
    RobotTrack,
    frame_times,
    load_track,
    sample_track,
    track_from_runlog,
)
from triswerve.errors import LogError
from triswerve.geometry import transform_points
from triswerve.io import ProgressFn, no_progress
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon
    from matplotlib.text import Text

__all__ = ["RobotTrack", "animate_run", "frame_times", "load_track", "render_frames",
           "sample_track", "track_from_runlog"]


def render_frames(track: RobotTrack, params: RobotParams, *, reference: FloatArray | None = None,
                  fps: float = 20.0, speed: float = 1.0, size_px: int = 560,
                  max_frames: int = 400, progress: ProgressFn = no_progress
                  ) -> Iterator[NDArray[np.uint8]]:
    """Yield the animation's RGB frames (uint8, shape (H, W, 3)), drawn with matplotlib.

    Parameters
    ----------
    track : RobotTrack
        The run; module angles are drawn when present (their count must match ``params``).
    params : RobotParams
        The robot drawn: footprint, module positions, wheel size.
    reference : array (M, 2), optional
        Path drawn under the robot; default ``track.reference``.
    fps, speed, max_frames
        Frame rate, playback speed (x real time) and frame cap; see :func:`frame_times`.
    size_px : int
        Side of the square frame [pixels].
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = params.n_modules
    if track.n_modules is not None and track.n_modules != n:
        raise LogError(f"the log has {track.n_modules} modules; robot '{params.name}' has {n} "
                       "(pass the run's robot with --robot)")
    ref = track.reference if reference is None else np.asarray(reference, dtype=float)
    times, used_speed = frame_times(track.t, fps, speed, max_frames)
    poses, angles = sample_track(track, times)

    dpi = 100
    fig = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
    ax = fig.add_axes((0.14, 0.09, 0.82, 0.86))
    _frame_axes(ax, track, ref, params)
    robot = _RobotArtists.draw(ax, params)
    ax.legend(loc="upper right", fontsize=8)
    canvas_w, canvas_h = fig.canvas.get_width_height()
    canvas = FigureCanvasAgg(fig)
    k_of = np.clip(np.searchsorted(track.t, times + 1e-9, side="right") - 1, 0, len(track) - 1)
    total = len(times)
    for i, (tt, pose) in enumerate(zip(times, poses, strict=True)):
        robot.trail.set_data(track.poses[: k_of[i] + 1, 0], track.poses[: k_of[i] + 1, 1])
        robot.move(params, pose, angles[i] if angles is not None else np.zeros(n))
        robot.label.set_text(f"t = {tt - track.t[0]:5.2f} s  ({used_speed:.3g}x)")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        yield rgba[:canvas_h, :canvas_w, :3].copy()
        progress(i + 1, total, "frames")


def _frame_axes(ax: Axes, track: RobotTrack, ref: FloatArray | None,
                params: RobotParams) -> None:
    """Square limits around the whole run and reference, labels, grid, the reference."""
    pts = [track.poses[:, :2]] + ([ref] if ref is not None else [])
    allp = np.vstack(pts)
    pad = params.circumradius * 1.5 + 0.05
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    half = 0.5 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], "--", color="0.45", lw=1.0, label="reference")


@dataclass
class _RobotArtists:
    """The artists moved every frame: trail, body, heading tick, wheels, time label."""

    trail: Line2D
    body: Polygon
    heading: Line2D
    wheels: list[Line2D]
    wheel_len: float
    label: Text

    @classmethod
    def draw(cls, ax: Axes, params: RobotParams) -> _RobotArtists:
        from matplotlib.patches import Polygon

        (trail,) = ax.plot([], [], "-", color="tab:blue", lw=1.3, label="robot")
        body = Polygon(params.footprint, closed=True, fc=(0.2, 0.45, 0.8, 0.35),
                       ec="tab:blue", lw=1.2)
        ax.add_patch(body)
        (heading,) = ax.plot([], [], "-", color="tab:red", lw=1.5)
        wheel_len = max(2.0 * params.wheel_radius, 0.1 * params.circumradius)
        wheels = [ax.plot([], [], "-", color="k", lw=3.0, solid_capstyle="butt")[0]
                  for _ in range(params.n_modules)]
        label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
        return cls(trail, body, heading, wheels, wheel_len, label)

    def move(self, params: RobotParams, pose: FloatArray, delta: FloatArray) -> None:
        """Put the body, heading tick and wheels (steered by ``delta`` [rad]) at ``pose``."""
        self.body.set_xy(transform_points(params.footprint, pose))
        tip = transform_points(np.array([[0.0, 0.0], [0.6 * params.circumradius, 0.0]]), pose)
        self.heading.set_data(tip[:, 0], tip[:, 1])
        centres = transform_points(params.module_positions, pose)
        for j, ln in enumerate(self.wheels):
            a = pose[2] + delta[j]
            d = 0.5 * self.wheel_len * np.array([math.cos(a), math.sin(a)])
            seg = np.stack([centres[j] - d, centres[j] + d])
            ln.set_data(seg[:, 0], seg[:, 1])


def animate_run(track: RobotTrack, params: RobotParams, out: str | Path, *,
                reference: FloatArray | None = None, fps: float = 20.0, speed: float = 1.0,
                size_px: int = 560, max_frames: int = 400,
                progress: ProgressFn = no_progress) -> Path:
    """Write the top-down animation of ``track`` to ``out`` (``.gif`` or ``.mp4``).

    Written atomically; see :func:`render_frames` for the parameters and
    :func:`triswerve.analysis.video.write_frames` for the formats.

    Raises
    ------
    VideoUnavailable
        For ``.mp4`` without imageio-ffmpeg installed, or an unknown suffix.
    LogError
        If the log's module count does not match ``params``.
    """
    from triswerve.analysis.video import check_video_suffix, write_frames

    out = Path(out)
    check_video_suffix(out)
    frames = render_frames(track, params, reference=reference, fps=fps, speed=speed,
                           size_px=size_px, max_frames=max_frames, progress=progress)
    write_frames(frames, out, fps=fps)
    return out
