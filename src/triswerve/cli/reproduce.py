"""``triswerve reproduce``: the paper's experiments, tables and figures in one folder."""

from __future__ import annotations

import argparse
import sys

from triswerve.cli.common import add_out_argument, add_robot_argument, out_folder
from triswerve.cli.progress import progress_printer

COMMAND = "reproduce"
HELP = "reproduce the paper's experiments (Table 1, fits, Table 2, Figs. 7-12, trade-off)"
ORDER = 10

PLANT_NAMES = ("mujoco", "actuated", "kinematic")


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Reproduce Xu et al. 2025 §4 on a simulated robot and write table1.csv/png, "
        "horizon_fit.json, table2.csv/md, the straight-line and complex-curve figures, "
        "tradeoff.csv/png and REPORT.md into --out.  Accuracy results are identical for "
        "any --jobs; compute times come from a serial pass in this process.")
    parser.add_argument(
        "--plant", choices=PLANT_NAMES, default=None,
        help="simulated robot (default: mujoco, the physics plant, when it builds — a run "
             "costs about as much as on 'actuated', so the time budget holds; otherwise "
             "actuated: module lags, rate limits, latency, noise). 'kinematic' integrates the "
             "command exactly: no lag, latency or noise")
    parser.add_argument("--quick", action="store_true",
                        help="fewer curvatures, horizons and weights, shorter arcs, the "
                             "error-increment runs on the complex curve only (30-40 s "
                             "of CPU; same files and columns)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="worker processes for the sweeps (default: one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the sweeps on a Dask distributed scheduler "
                             "(tcp://host:port) instead of local processes")
    parser.add_argument("--mcap", action="store_true",
                        help="also write every Table-2 run as bags/<run>.mcap, a ROS 2 bag "
                             "for Foxglove (re-runs them; needs triswerve[ros])")
    add_robot_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from triswerve.experiments.executor import make_executor
    from triswerve.experiments.reproduce import reproduce

    if args.mcap:
        from triswerve.ros import require_rosbags

        require_rosbags()  # before the sweeps, not after
    executor = make_executor(args.jobs, args.scheduler)
    print(f"reproduce: {'quick' if args.quick else 'default'} settings, executor "
          f"{executor.name}, output {args.out}", file=sys.stderr)
    with out_folder(args) as tmp:
        res = reproduce(tmp, plant=args.plant, quick=args.quick, robot=args.robot,
                        executor=executor, progress=progress_printer("reproduce"),
                        bags=args.mcap)
    print(f"plant: {res.plant.name} ({res.plant.reason})", file=sys.stderr)
    print(f"wrote {len(res.files)} files into {args.out} in {res.wall_s:.1f} s; "
          f"see {args.out / 'REPORT.md'}")
    return 0
