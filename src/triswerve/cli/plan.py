"""``triswerve plan``: plan a footprint-aware path on a map; write CSV, JSON and a figure."""

from __future__ import annotations

import argparse
import sys

from triswerve.cli.common import (
    add_footprint_argument,
    add_out_argument,
    add_robot_argument,
    out_folder,
    parse_floats,
    robot_from_args,
)
from triswerve.errors import ConfigError

COMMAND = "plan"
HELP = "plan a collision-free path for the robot's real footprint on a map"
ORDER = 20


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--map", default="paper", metavar="paper|doorway|FILE",
                        help="built-in map name, a map TOML/JSON file, or a ROS/Nav2 "
                             "occupancy grid map.yaml (default: paper)")
    parser.add_argument("--start", default=None, metavar="X,Y,THETA",
                        help="start pose [m, m, rad] (default: the map's start)")
    parser.add_argument("--goal", default=None, metavar="X,Y,THETA",
                        help="goal pose [m, m, rad] (default: the map's goal)")
    parser.add_argument("--planner", choices=("se2", "triangulation"), default="se2",
                        help="SE(2) lattice A* or free-space triangulation (default: se2)")
    parser.add_argument("--resolution", type=float, default=0.05, metavar="M",
                        help="lattice spacing [m] (default: 0.05)")
    parser.add_argument("--heading-bins", type=int, default=36, metavar="N",
                        help="heading bins per turn (default: 36)")
    add_robot_argument(parser)
    add_footprint_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from triswerve.io import save_figure, write_csv, write_json
    from triswerve.planning.maps import load_map
    from triswerve.planning.planner import plan
    from triswerve.planning.plot import plot_plan

    world_map = load_map(args.map)
    robot = robot_from_args(args)
    if not (args.resolution > 0 and np.isfinite(args.resolution)):
        raise ConfigError(f"--resolution: expected a positive number [m], got {args.resolution}")
    if args.heading_bins < 1:
        raise ConfigError(f"--heading-bins: expected a positive integer, got {args.heading_bins}")

    def pose(text: str | None, default: tuple[float, float, float] | None, name: str
             ) -> tuple[float, ...]:
        if text is not None:
            return parse_floats(text, 3, name)
        if default is None:
            raise ConfigError(f"{name}: the map '{world_map.name}' names none; give X,Y,THETA")
        return default

    start = pose(args.start, world_map.start, "--start")
    goal = pose(args.goal, world_map.goal, "--goal")
    out = args.out
    with out_folder(args) as tmp:
        path = plan(world_map, robot, start, goal, planner=args.planner,
                    resolution=args.resolution, heading_bins=args.heading_bins)
        rows = np.column_stack([path.s, path.poses, path.kappa])
        write_csv(tmp / "path.csv", ["s", "x", "y", "theta", "kappa"], rows)
        write_json(tmp / "summary.json", {
            "map": world_map.name,
            "robot": robot.name,
            "start": list(start),
            "goal": list(goal),
            **path.summary(),
        })
        save_figure(plot_plan(world_map, path, robot.footprint), tmp / "plan.png", dpi=110)
    print(f"{path.planner}: {path.length_m:.3f} m in {path.planning_time_s:.2f} s, "
          f"min clearance {path.min_clearance_m * 1000:.1f} mm, "
          f"max curvature {path.max_curvature_per_m:.2f} 1/m -> {out}", file=sys.stderr)
    return 0
