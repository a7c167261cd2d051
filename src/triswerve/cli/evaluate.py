"""``triswerve evaluate``: metrics and figures of a recorded pose log against a reference."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from triswerve.cli.common import add_out_argument, add_robot_argument, out_folder, robot_from_args
from triswerve.cli.exports import (
    add_bag_arguments,
    add_export_arguments,
    load_log_and_reference,
    write_tum_pair,
)

COMMAND = "evaluate"
HELP = ("evaluate a recorded pose log (t,x,y,theta CSV, TUM or a ROS 2 bag) against a "
        "reference; write summary and figure")
ORDER = 40


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--log",
        type=Path,
        required=True,
        metavar="FILE|BAG",
        help="pose log: header with t,x,y,theta (comma or whitespace separated), a TUM file "
        "(t x y z qx qy qz qw), or a ROS 2 bag (folder, .mcap or .db3; needs --topic)",
    )
    parser.add_argument(
        "--reference",
        required=True,
        metavar="NAME|FILE.csv|TOPIC",
        help="the reference: a built-in trajectory, a trajectory/path CSV, or (for a bag) "
        "a nav_msgs/Path topic in it",
    )
    add_bag_arguments(parser)
    parser.add_argument(
        "--speed",
        type=float,
        default=None,
        metavar="V",
        help="speed cap [m/s] used to time-parametrise a path reference",
    )
    parser.add_argument(
        "--sort",
        action="store_true",
        help="sort rows that are out of time order instead of rejecting the log",
    )
    parser.add_argument(
        "--time-offset",
        type=float,
        default=None,
        metavar="S",
        help="log time + S = reference time [s] (default: the log's first "
        "sample is the reference's start)",
    )
    search = parser.add_mutually_exclusive_group()
    search.add_argument(
        "--global-search",
        action="store_true",
        help="kept for old scripts: the default search already finds the nearest path "
        "point over the whole path, following the robot along it (right for any clock "
        "offset, keeps the pass at a crossing)",
    )
    search.add_argument(
        "--window",
        type=_window,
        default=None,
        metavar="M",
        help="instead, search only within M metres of arc length of the time-indexed "
        "reference point (the old behaviour: lag beyond M reads as lateral error); "
        "'inf' = the whole path per sample, without continuity",
    )
    add_export_arguments(parser, mcap=False)
    add_robot_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def _window(text: str) -> float:
    try:
        w = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres, got '{text}'") from None
    if not w > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of metres, got {text}")
    return w


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from triswerve.analysis.evaluate import evaluate_log
    from triswerve.analysis.metrics import summary_dict
    from triswerve.analysis.plots import plot_tracking
    from triswerve.io import write_json

    params = robot_from_args(args)
    out: Path = args.out
    with out_folder(args) as tmp:
        pose_log, reference = load_log_and_reference(args, params)
        window: float | None = args.window  # None (also with --global-search): continuous
        ev = evaluate_log(pose_log, reference, time_offset=args.time_offset, window=window)
        summary = summary_dict(
            ev.metrics, reference=reference.name, robot=params.name, **ev.report(pose_log)
        )
        write_json(tmp / "summary.json", summary)
        plot_tracking(
            ev.log,
            reference,
            tmp / "tracking.png",
            window=window,
            title=f"recorded log {args.log.name} against {reference.name}",
        )
        names = ["summary.json", "tracking.png"]
        if args.export_tum:
            ref = reference.states
            ref_at = np.column_stack([np.interp(ev.log.t, reference.t, ref[:, i])
                                      for i in range(3)])
            names += [f.name for f in write_tum_pair(tmp, pose_log.t, pose_log.poses, ref_at)]
    files = [out / n for n in names]
    m = ev.metrics
    print(
        f"{args.log}: {m.steps} samples against {reference.name}: lateral max "
        f"{1e3 * m.lateral_error_max_m:.2f} mm, RMSE {1e3 * m.lateral_error_rmse_m:.2f} mm; "
        f"heading max {m.heading_error_max_deg:.3f} deg, RMSE {m.heading_error_rmse_deg:.3f} deg"
    )
    if pose_log.gaps:
        print(
            f"  note: {len(pose_log.gaps)} gap(s) in the log, "
            f"{summary['log_gap_time_s']:.3f} s without pose",
            file=sys.stderr,
        )
    print(f"wrote {', '.join(str(f) for f in files)}", file=sys.stderr)
    return 0
