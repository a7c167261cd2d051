"""``triswerve navigate``: plan on a map, track the plan, check the executed footprint."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from triswerve.cli.common import (
    add_footprint_argument,
    add_out_argument,
    add_robot_argument,
    add_tracking_arguments,
    check_positive,
    check_tracking_arguments,
    out_folder,
    parse_floats,
    robot_from_args,
)
from triswerve.cli.exits import EXIT_UNHEALTHY
from triswerve.cli.exports import add_export_arguments, check_export_arguments, write_run_exports
from triswerve.cli.progress import progress_printer
from triswerve.errors import ConfigError
from triswerve.outputs import published

COMMAND = "navigate"
HELP = ("plan on a map for the robot's footprint, track the plan on a simulated robot, "
        "check the executed footprint")
ORDER = 25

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
    add_tracking_arguments(parser)
    parser.add_argument("--speed", type=float, default=None, metavar="V",
                        help="cap on the reference's body speed [m/s] (default: the robot's "
                             "limits.reference_fraction of its max body speed, leaving the "
                             "tracker room to correct)")
    add_export_arguments(parser)
    add_robot_argument(parser)
    add_footprint_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from triswerve.config import load_run_config
    from triswerve.navigate import navigate, save_navigation
    from triswerve.planning.maps import load_map

    check_positive(args.resolution, "--resolution", "m")
    check_tracking_arguments(args)
    check_export_arguments(args)
    if args.heading_bins < 1:
        raise ConfigError(f"--heading-bins: expected a positive integer, got {args.heading_bins}")
    # Cheap checks first: a typo in a pose or a file fails before anything is planned.
    world_map = load_map(args.map)
    start = _pose(args.start, world_map.start, "--start", world_map.name)
    goal = _pose(args.goal, world_map.goal, "--goal", world_map.name)
    params = robot_from_args(args)
    cfg = load_run_config(args.config)
    with out_folder(args) as tmp:
        result = navigate(world_map, params, start, goal, planner=args.planner,
                          controller=args.controller, model=args.model, plant=args.plant,
                          config=cfg, seed=args.seed, max_deviation_m=args.max_deviation,
                          speed=args.speed, horizon=args.horizon, resolution=args.resolution,
                          heading_bins=args.heading_bins, dt=args.dt,
                          progress=progress_printer(f"navigate {world_map.name}"))
        written = save_navigation(tmp, result, world_map, params)
        written += write_run_exports(args, result.tracking.log, result.trajectory, params,
                                     world_map=world_map, out=tmp)
        files = published(written, tmp, args.out)
    print(_format(result.summary))
    print(f"wrote {', '.join(str(f) for f in files)}", file=sys.stderr)
    if not result.healthy:
        print(f"triswerve navigate: run failed: {'; '.join(result.reasons)}", file=sys.stderr)
        return EXIT_UNHEALTHY
    return 0


def _pose(text: str | None, default: tuple[float, float, float] | None, name: str,
          map_name: str) -> tuple[float, ...]:
    if text is not None:
        return parse_floats(text, 3, name)
    if default is None:
        raise ConfigError(f"{name}: the map '{map_name}' names none; give X,Y,THETA")
    return default


def _format(s: dict[str, Any]) -> str:
    def num(v: Any, fmt: str, scale: float = 1.0) -> str:
        return "n/a" if v is None else format(scale * v, fmt)

    p, tr, tk, ex = s["plan"], s["trajectory"], s["tracking"], s["execution"]
    at = ex["min_clearance_at"]
    where = ("" if at is None else
             f" at t = {at['t_s']:.2f} s ({at['x_m']:.3f}, {at['y_m']:.3f}), {at['nearest']}")
    return (
        f"navigate {s['map']}: {tuple(s['start'])} -> {tuple(s['goal'])}\n"
        f"  plan       {p['planner']}: {p['length_m']:.3f} m in {p['planning_time_s']:.2f} s, "
        f"min clearance {1e3 * p['min_clearance_m']:.1f} mm, max curvature "
        f"{p['max_curvature_per_m']:.2f} 1/m\n"
        f"  reference  {tr['duration_s']:.2f} s, max speed {tr['max_speed_mps']:.2f} m/s "
        f"(cap {tr['speed_cap_mps']:.2f})\n"
        f"  tracking   {tk['controller']} ({tk['model']}) on {tk['plant']}, {tk['steps']} steps: "
        f"lateral max {1e3 * tk['lateral_error_max_m']:.2f} mm, "
        f"RMSE {1e3 * tk['lateral_error_rmse_m']:.2f} mm; heading max "
        f"{tk['heading_error_max_deg']:.3f} deg; along max "
        f"{1e3 * tk['along_track_error_max_m']:.2f} mm\n"
        f"  health     {'healthy' if tk['healthy'] else 'FAILED'}; guard "
        f"{tk['guard_activations']} steps, constraints active {tk['constrained_steps']} steps, "
        f"solver failures {tk['solver_failures']}; step max "
        f"{num(tk['step_time_max_us'], '.0f')} us\n"
        f"  executed   {ex['collisions']} poses in collision; min clearance "
        f"{num(ex['min_clearance_m'], '.1f', 1e3)} mm{where} (reference "
        f"{num(ex['reference_min_clearance_m'], '.1f', 1e3)} mm)\n"
        f"  verdict    {'healthy' if s['healthy'] else 'FAILED'}"
    )
