"""``triswerve trajectory``: build a reference trajectory, write its CSV and a figure."""

from __future__ import annotations

import argparse
import sys

from triswerve.cli.common import add_out_argument, add_robot_argument, out_folder, robot_from_args
from triswerve.cli.progress import progress_printer
from triswerve.errors import TrajectoryError
from triswerve.types import DEFAULT_DT

COMMAND = "trajectory"
HELP = "build a reference trajectory (built-in or CSV) within the robot's limits; write CSV + PNG"
ORDER = 10


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "spec", metavar="NAME|FILE.csv",
        help="a built-in (straight, circle, figure-eight, complex) or a CSV file with "
             "columns t,x,y,theta (time-stamped) or x,y[,theta] (a path)",
    )
    parser.add_argument("--speed", type=float, default=None, metavar="V",
                        help="cap on the body speed [m/s] (not for time-stamped CSV)")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, metavar="S",
                        help=f"sample period [s] (default {DEFAULT_DT:g})")
    parser.add_argument("--smooth", type=float, default=None, metavar="M",
                        help="local-fit window [m] for noisy CSV points (0: as given; "
                             "default: 0.01 for points closer than 5 mm, else 0)")
    parser.add_argument("--retime", action="store_true",
                        help="time-stamped CSV: drop its times and time its poses within the "
                             "robot's limits (without it, a file beyond them is refused)")
    add_robot_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def _positive(value: float | None, name: str, allow_zero: bool = False) -> None:
    if value is None:
        return
    ok = value == value and abs(value) != float("inf") and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise TrajectoryError(f"{name}: expected a {'non-negative' if allow_zero else 'positive'}"
                              f" number, got {value}")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from triswerve.io import save_figure
    from triswerve.reference import load_trajectory, write_trajectory_csv
    from triswerve.reference.plot import plot_trajectory

    _positive(args.speed, "--speed")
    _positive(args.dt, "--dt")
    _positive(args.smooth, "--smooth", allow_zero=True)
    params = robot_from_args(args)
    out = args.out
    with out_folder(args) as tmp:
        traj = load_trajectory(args.spec, params, speed=args.speed, dt=args.dt,
                               smoothing=args.smooth, retime=args.retime,
                               progress=progress_printer(f"trajectory {args.spec}"))
        write_trajectory_csv(tmp / "trajectory.csv", traj)
        save_figure(plot_trajectory(traj, params), tmp / "trajectory.png", dpi=120)
    print(
        f"{traj.name}: duration {traj.duration:.2f} s, length {traj.s[-1]:.3f} m, "
        f"max speed {float(np.max(traj.speed)):.3f} m/s, "
        f"max |kappa| {float(np.max(np.abs(traj.kappa))):.3f} 1/m "
        f"({len(traj)} samples at dt {traj.dt:g} s)"
    )
    print(f"wrote {out / 'trajectory.csv'} and {out / 'trajectory.png'}", file=sys.stderr)
    return 0
