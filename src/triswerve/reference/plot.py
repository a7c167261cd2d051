"""Figure of a reference trajectory: path coloured by speed, speed / curvature / yaw rate."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_trajectory(traj: Trajectory, params: RobotParams | None = None) -> Figure:
    """A matplotlib Figure (Agg backend, never shown) summarising ``traj``.

    Left: the path in {W} coloured by speed, with a colourbar and body-x arrows showing
    the heading.  Right, against arc length: speed, curvature and yaw rate, with the
    robot's limits as dashed lines when ``params`` is given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    xy = traj.states[:, :2]
    v = traj.speed
    fig = plt.figure(figsize=(12, 6), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.25, 1])
    ax = fig.add_subplot(grid[:, 0])
    seg = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(list(seg), cmap="viridis", linewidths=3)
    lc.set_array(v[:-1])
    ax.add_collection(lc)
    ax.margins(0.08)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    fig.colorbar(lc, ax=ax, label="speed [m/s]", shrink=0.8)
    every = max(len(traj) // 25, 1)
    th = traj.states[::every, 2]
    span = float(np.max(np.ptp(xy, axis=0))) or 1.0
    ax.quiver(xy[::every, 0], xy[::every, 1], np.cos(th), np.sin(th), color="tab:red",
              angles="xy", scale_units="xy", scale=1.0 / (0.06 * span), width=0.004,
              label="heading (body x)", zorder=3)
    ax.plot(*xy[0], "o", color="k", label="start")
    ax.plot(*xy[-1], "s", color="k", label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{traj.name}: {traj.s[-1]:.2f} m in {traj.duration:.2f} s")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)

    s = traj.s
    ax_v = fig.add_subplot(grid[0, 1])
    ax_v.plot(s, v, color="tab:blue")
    ax_v.set_ylabel("speed [m/s]")
    ax_k = fig.add_subplot(grid[1, 1], sharex=ax_v)
    ax_k.plot(s, traj.kappa, color="tab:green")
    ax_k.set_ylabel("curvature [1/m]")
    # Always show kappa = 0, so spline round-off on a circle does not fill the axis.
    kmin, kmax = min(float(traj.kappa.min()), 0.0), max(float(traj.kappa.max()), 0.0)
    pad = 0.1 * max(kmax - kmin, 0.1)
    ax_k.set_ylim(kmin - pad, kmax + pad)
    ax_w = fig.add_subplot(grid[2, 1], sharex=ax_v)
    ax_w.plot(s, traj.controls[:, 2], color="tab:purple")
    ax_w.set_ylabel("yaw rate [rad/s]")
    ax_w.set_xlabel("arc length s [m]")
    if params is not None:
        lim = params.limits
        ax_v.axhline(lim.max_body_speed, ls="--", color="grey", lw=1, label="max body speed")
        ax_v.legend(loc="lower center", fontsize="small")
        for sign in (-1, 1):
            ax_w.axhline(sign * lim.max_yaw_rate, ls="--", color="grey", lw=1)
    for a in (ax_v, ax_k, ax_w):
        a.grid(alpha=0.3)
    return fig
