"""``triswerve stress``: a campaign of random feasible cases, each run and checked."""

from __future__ import annotations

import argparse
import sys

from triswerve.cli.common import (
    CONTROLLERS,
    PLANT_NAMES,
    add_out_argument,
    add_robot_argument,
    out_folder,
)
from triswerve.cli.exits import EXIT_UNHEALTHY
from triswerve.cli.progress import progress_printer

COMMAND = "stress"
HELP = "stress campaign: random feasible references tracked and checked against every limit"
ORDER = 25

MODELS = ("body", "module")
EXIT_FAILED = EXIT_UNHEALTHY
"""Exit status when any case failed (that of a failed run)."""


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Generate --runs random references within the robot's limits (smooth line / arc / "
        "clothoid paths; tangent, fixed, spin and stop-and-turn headings; random speed caps "
        "and start offsets; optional faults), track each with `triswerve track`'s machinery, "
        "and check every run from its log alone: finite values, every command within every "
        "limit, divergence, convergence, step time.  Writes stress.csv, stress.json, "
        "stress.png, cases/ and failures/ (each with case.csv and the exact `triswerve "
        "track` command) into --out.  Exit status 4 when any case failed.  See "
        "docs/stress.md.")
    parser.add_argument("--runs", type=int, required=True, metavar="N", help="number of cases")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="campaign seed: case i follows from (S, i) (default 0)")
    parser.add_argument("--plant", nargs="+", choices=PLANT_NAMES,
                        default=["kinematic", "actuated"], metavar="PLANT",
                        help="plants to cycle through: kinematic, actuated, mujoco "
                             "(default: kinematic actuated)")
    parser.add_argument("--model", nargs="+", choices=MODELS, default=list(MODELS),
                        metavar="MODEL", help="control models to cycle through "
                                              "(default: body module)")
    parser.add_argument("--controller", nargs="+", choices=CONTROLLERS,
                        default=list(CONTROLLERS), metavar="CTRL",
                        help="controllers to cycle through (default: dmpc mpc)")
    parser.add_argument("--faults", action="store_true",
                        help="give half the cases on the actuated / mujoco plants one random "
                             "fault (divergence and convergence failures are then excused)")
    parser.add_argument("--replays", type=int, default=2, metavar="R",
                        help="re-runs of a case with steps over 1000 us: a step counts only if "
                             "it is slow in every run, so machine noise does not (default 2; "
                             "0: count slow steps, never fail on them)")
    parser.add_argument("--jobs", type=int, default=None, metavar="J",
                        help="worker processes (default 1: serial, in this process)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the cases on a Dask distributed scheduler (tcp://host:port) "
                             "instead of local processes")
    parser.add_argument("--mcap", action="store_true",
                        help="also write each failing case's run as failures/<i>/run.mcap, a "
                             "ROS 2 bag for Foxglove (re-runs the case; needs triswerve[ros])")
    add_robot_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from triswerve.experiments.executor import make_executor
    from triswerve.robot.params import load_robot
    from triswerve.stress.campaign import CampaignSettings, run_campaign
    from triswerve.stress.report import format_table, write_case_bags, write_report

    settings = CampaignSettings(
        runs=args.runs, seed=args.seed, plants=tuple(args.plant), models=tuple(args.model),
        controllers=tuple(args.controller), faults=args.faults, robot=args.robot,
        replays=args.replays)
    params = load_robot(args.robot)
    if args.mcap:
        from triswerve.ros import require_rosbags

        require_rosbags()  # before the campaign, not after
    executor = make_executor(args.jobs if args.jobs is not None else 1, args.scheduler)
    print(f"stress: {settings.runs} cases, seed {settings.seed}, executor {executor.name}, "
          f"output {args.out}", file=sys.stderr)
    with out_folder(args) as tmp:
        result = run_campaign(settings, params=params, executor=executor,
                              progress=progress_printer("stress"))
        write_report(result, tmp)
        if args.mcap and result.failures:
            write_case_bags(result.failures, tmp, params, progress_printer("stress bags"))
    print(format_table(result))
    failed = len(result.failures)
    if failed:
        print(f"triswerve stress: {failed} of {settings.runs} cases failed; see "
              f"{args.out / 'stress.csv'} and {args.out / 'failures'}/", file=sys.stderr)
        return EXIT_FAILED
    print(f"triswerve stress: all {settings.runs} cases passed in {result.wall_s:.1f} s; "
          f"see {args.out / 'stress.csv'}", file=sys.stderr)
    return 0
