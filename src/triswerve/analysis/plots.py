"""Figures of a tracking run (the paper's Figs. 7–12 in one page)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from triswerve.analysis.history import CurvatureHistory
from triswerve.analysis.metrics import DEFAULT_WINDOW_M, PathErrors, path_errors
from triswerve.io import save_figure
from triswerve.reference.trajectory import Trajectory
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from triswerve.sim.faults.types import Fault


def run_events(faults: Iterable[Fault], stop_time_s: float | None) -> list[tuple[float, str]]:
    """(time [s], label) of each fault's onset (faults with a ``start`` time) and of the
    safety stop, for :func:`plot_tracking`'s ``events``."""
    out = []
    for f in faults:
        start = getattr(f, "start", None)  # only the timed kinds have an onset
        if isinstance(start, (int, float)):
            out.append((float(start), f"{f.kind} onset"))
    if stop_time_s is not None:
        out.append((float(stop_time_s), "safety stop"))
    return out


def plot_tracking(log: CurvatureHistory, trajectory: Trajectory, path: str | Path, *,
                  title: str | None = None, window: float | None = DEFAULT_WINDOW_M,
                  events: Sequence[tuple[float, str]] = ()) -> Path:
    """Write ``tracking.png``-style figure of a run.

    Left: reference and actual path in {W} (equal axes), start, the robot's end and the
    reference's end marked, and the robot's position at each event.  Right, over time:
    lateral error [mm], heading error [deg], reference curvature [1/m] with the
    prediction horizon used [steps] on a second axis; events as vertical lines.

    Parameters
    ----------
    log : CurvatureHistory
        The run: a :class:`~triswerve.sim.runlog.RunLog`, an evaluated pose log, or
        anything with ``t``, ``true_pose``, ``horizon`` (None: none drawn) and ``kappa_ref``.
    trajectory : Trajectory
        The reference the run tracked.
    path : str or Path
        Output PNG; written atomically.
    title : str, optional
        Figure title (default: the trajectory's name).
    window : float or None
        Nearest-point search window of the path errors [m], as in the metrics.
    events : sequence of (float, str)
        (time [s], label), e.g. fault onsets and the safety stop (:func:`run_events`).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e = path_errors(log.t, log.true_pose, trajectory, window=window)
    fig = plt.figure(figsize=(13, 7.5), layout="constrained")
    gs = fig.add_gridspec(3, 2, width_ratios=(1.15, 1.0))
    ax_path = fig.add_subplot(gs[:, 0])
    ax_lat = fig.add_subplot(gs[0, 1])
    ax_head = fig.add_subplot(gs[1, 1], sharex=ax_lat)
    ax_k = fig.add_subplot(gs[2, 1], sharex=ax_lat)
    _path_panel(ax_path, log, trajectory, events)
    _error_panels(ax_lat, ax_head, log.t, e)
    _curvature_panel(ax_k, log)
    for j, (te, what) in enumerate(events):
        for ax in (ax_lat, ax_head, ax_k):
            ax.axvline(te, color=f"C{(j + 4) % 10}", lw=1.0, ls="--",
                       label=what if ax is ax_lat else None)
    if events:
        ax_lat.legend(fontsize=8, loc="best")
    for label in ax_lat.get_xticklabels() + ax_head.get_xticklabels():
        label.set_visible(False)

    fig.suptitle(title or f"tracking: {trajectory.name}")
    path = Path(path)
    save_figure(fig, path, dpi=120)
    return path


def _path_panel(ax: Axes, log: CurvatureHistory, trajectory: Trajectory,
                events: Sequence[tuple[float, str]]) -> None:
    """Reference and true path in {W}, start and ends marked, the robot at each event."""
    ref = trajectory.states
    ax.plot(ref[:, 0], ref[:, 1], "--", color="0.35", lw=1.5, label="reference")
    ax.plot(log.true_pose[:, 0], log.true_pose[:, 1], color="C0", lw=1.2,
            label="robot (true)")
    # Hollow start ring, small end square: closed paths (figure-eight) show both.
    ax.plot(*ref[0, :2], "o", mfc="none", mec="C2", mew=2, ms=11, label="start")
    ax.plot(*log.true_pose[-1, :2], "s", color="C3", ms=6, label="robot's end")
    ax.plot(*ref[-1, :2], "x", color="0.35", ms=7, mew=1.5, label="reference end")
    t = log.t
    for j, (te, what) in enumerate(events):
        i = min(int(np.searchsorted(t, te)), len(t) - 1)
        ax.plot(*log.true_pose[i, :2], "v^D*"[j % 4], color=f"C{(j + 4) % 10}", ms=8,
                label=f"{what} (t = {te:.2f} s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("path in {W}")


def _error_panels(ax_lat: Axes, ax_head: Axes, t: FloatArray, e: PathErrors) -> None:
    """Lateral error [mm] and heading error [deg] over time."""
    ax_lat.plot(t, 1e3 * e.lateral, color="C0", lw=1.0)
    ax_lat.axhline(0.0, color="0.5", lw=0.6)
    ax_lat.set_ylabel("lateral error [mm]\n(left +)")
    ax_lat.grid(True, alpha=0.3)
    ax_head.plot(t, np.degrees(e.heading), color="C1", lw=1.0)
    ax_head.axhline(0.0, color="0.5", lw=0.6)
    ax_head.set_ylabel("heading error [deg]")
    ax_head.grid(True, alpha=0.3)


def _curvature_panel(ax: Axes, log: CurvatureHistory) -> None:
    """Reference curvature over time, with the horizon used on a second axis."""
    t = log.t
    ax.plot(t, log.kappa_ref, color="C4", lw=1.0, label="curvature κ")
    ax.set_ylabel("κ [1/m]", color="C4")
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    # A recorded pose log (``triswerve evaluate``) has no horizon to show.
    horizon = log.horizon
    if horizon is not None and len(horizon):
        ax_np = ax.twinx()
        ax_np.step(t, horizon, where="post", color="C2", lw=1.0, label="horizon Np")
        ax_np.set_ylabel("Np [steps]", color="C2")
        lo, hi = int(np.min(horizon)), int(np.max(horizon))
        ax_np.set_ylim(lo - 1, hi + 1)
