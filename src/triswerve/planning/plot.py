"""Figure of a map with a planned path and the footprint drawn along it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from triswerve.planning.collision import CollisionChecker, footprint_at
from triswerve.planning.maps import Map, PolygonObstacle
from triswerve.planning.planner import PlannedPath

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_plan(world_map: Map, path: PlannedPath, footprint: np.ndarray,
              every_m: float = 0.4) -> Figure:
    """A matplotlib figure: obstacles (and occupied grid cells), walls, the path,
    footprints every ``every_m`` [m] along it (the pose of least clearance in red), and
    the curvature profile.  Uses the Agg backend; the caller saves it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    xmin, xmax, ymin, ymax = world_map.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, (ax, axk) = plt.subplots(2, 1, figsize=(10, 10 * aspect + 2.5),
                                  gridspec_kw={"height_ratios": [10 * aspect, 2.0]})
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec="k", lw=2))
    if world_map.grid is not None:
        g = world_map.grid
        gx0, gx1, gy0, gy1 = g.extent
        ax.imshow(np.where(g.occupied, 0.55, 1.0), cmap="gray", vmin=0.0, vmax=1.0,
                  origin="lower", extent=(gx0, gx1, gy0, gy1), interpolation="nearest")
    for ob in world_map.obstacles:
        v = ob.vertices if isinstance(ob, PolygonObstacle) else ob.boundary(96)
        ax.add_patch(Polygon(v, closed=True, fc="0.55", ec="0.3", lw=0.8))
    picks = np.unique(np.searchsorted(path.s, np.arange(0.0, path.s[-1], every_m)))
    picks = np.append(picks, len(path.s) - 1)
    for q in footprint_at(footprint, path.poses[picks]):
        ax.add_patch(Polygon(q, closed=True, fill=False, ec="tab:green", lw=0.7))
    tight = int(np.argmin(CollisionChecker(world_map, footprint).clearance(path.poses)))
    ax.add_patch(Polygon(footprint_at(footprint, path.poses[tight])[0], closed=True, fill=False,
                         ec="tab:red", lw=1.2, label="tightest pose"))
    ax.plot(path.poses[:, 0], path.poses[:, 1], "-", color="tab:blue", lw=1.5, label="path")
    ax.plot(*path.poses[0, :2], "o", color="tab:green", label="start")
    ax.plot(*path.poses[-1, :2], "*", color="tab:red", ms=12, label="goal")
    ax.set_xlim(xmin - 0.1, xmax + 0.1)
    ax.set_ylim(ymin - 0.1, ymax + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"map '{world_map.name}', planner {path.planner}: {path.length_m:.2f} m, "
                 f"min clearance {path.min_clearance_m * 1000:.1f} mm, "
                 f"max |kappa| {path.max_curvature_per_m:.2f} 1/m")
    ax.legend(loc="upper right", fontsize=8)
    axk.plot(path.s, path.kappa, color="tab:blue")
    axk.set_xlabel("arc length s [m]")
    axk.set_ylabel("curvature [1/m]")
    axk.grid(True, alpha=0.4)
    fig.tight_layout()
    return fig
