"""Options that export a run for other tools: ``--export-tum`` and ``--mcap``.

``track``, ``navigate`` and ``evaluate`` add them with :func:`add_export_arguments` and
write them with :func:`write_run_exports` (simulated runs) or the TUM writer directly.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from triswerve.outputs import staged

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from triswerve.analysis.pose_log import PoseLog
    from triswerve.planning.maps import Map
    from triswerve.reference.trajectory import Trajectory
    from triswerve.robot.params import RobotParams
    from triswerve.sim.runlog import RunLog

TUM_FILES = ("executed.tum", "reference.tum")
"""Names of the TUM files ``--export-tum`` writes into ``--out``."""


def add_export_arguments(parser: argparse.ArgumentParser, *, mcap: bool = True) -> None:
    """``--export-tum`` and (for simulated runs) ``--mcap FILE.mcap``."""
    parser.add_argument("--export-tum", action="store_true",
                        help=f"also write the executed and reference poses as TUM files "
                             f"({', '.join(TUM_FILES)}: t x y z qx qy qz qw) into --out")
    if mcap:
        parser.add_argument("--mcap", type=Path, default=None, metavar="FILE.mcap",
                            help="also write the run as a ROS 2 bag (MCAP) that Foxglove and "
                                 "'ros2 bag play' open (needs triswerve[ros]; "
                                 "docs/real-robot.md)")


def check_export_arguments(args: argparse.Namespace) -> None:
    """Fail before any work when ``--mcap`` cannot be written (no extra, bad name)."""
    if getattr(args, "mcap", None) is not None:
        from triswerve.ros import check_mcap_target

        check_mcap_target(args.mcap)


def write_tum_pair(out: Path, t: ArrayLike, executed: ArrayLike, reference: ArrayLike
                   ) -> list[Path]:
    """Write ``executed.tum`` and ``reference.tum`` (poses at the same times) into ``out``."""
    import numpy as np

    from triswerve.analysis.tum import write_tum

    files = [out / n for n in TUM_FILES]
    ts = np.asarray(t, dtype=float)
    write_tum(files[0], ts, np.asarray(executed, dtype=float))
    write_tum(files[1], ts, np.asarray(reference, dtype=float))
    return files


def write_run_exports(args: argparse.Namespace, log: RunLog, reference: Trajectory,
                      params: RobotParams, world_map: Map | None = None,
                      out: Path | None = None) -> list[Path]:
    """The files ``--export-tum`` and ``--mcap`` ask for, for a simulated run; the TUM
    pair goes into ``out`` (default ``--out``: the folder being written), the bag to
    ``--mcap``."""
    files: list[Path] = []
    if args.export_tum:
        files += write_tum_pair(out if out is not None else args.out, log.t, log.true_pose,
                                log.ref_pose)
    if getattr(args, "mcap", None) is not None:
        from triswerve.ros import write_run_mcap

        target = Path(args.mcap) if out is None else staged(args.mcap, args.out, out)
        target.parent.mkdir(parents=True, exist_ok=True)
        write_run_mcap(target, log, reference, params, world_map=world_map)
        files.append(target)
    return files


def add_bag_arguments(parser: argparse.ArgumentParser) -> None:
    """``--topic``, ``--frames`` and ``--time``: which poses of a ROS 2 bag to read."""
    parser.add_argument("--topic", default=None, metavar="TOPIC",
                        help="for a bag: the pose topic (nav_msgs/Odometry, geometry_msgs/"
                             "PoseStamped or PoseWithCovarianceStamped, or /tf)")
    parser.add_argument("--frames", default=None, type=_frames, metavar="PARENT,CHILD",
                        help="for a bag: keep these frames (TF: the chain, e.g. "
                             "map,base_link)")
    parser.add_argument("--time", choices=("header", "receive"), default="header",
                        help="for a bag: time from the header stamps (default) or the bag's "
                             "receive times")


def _frames(text: str) -> tuple[str, str]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(f"expected PARENT,CHILD frame names, got '{text}'")
    return parts[0], parts[1]


def load_log_and_reference(args: argparse.Namespace, params: RobotParams
                           ) -> tuple[PoseLog, Trajectory]:
    """The pose log of ``--log`` (CSV, TUM or a bag's ``--topic``) and ``--reference``
    (a built-in, a CSV, or a Path topic of the same bag)."""
    from triswerve.analysis.pose_log import load_pose_log
    from triswerve.errors import ConfigError
    from triswerve.reference import load_trajectory

    log_path: Path = args.log
    if log_path.is_dir() or log_path.suffix.lower() in (".mcap", ".db3"):
        from triswerve import ros  # a folder that is no bag gets the bag reader's message

        if args.topic is None:
            raise ConfigError(f"--log {log_path} is a bag: give the pose topic with --topic "
                              f"(it has {', '.join(sorted(ros.bag_topics(log_path)))})")
        pose_log = ros.load_bag_poses(log_path, args.topic, frames=args.frames,
                                      time=args.time, sort=args.sort)
        # A topic of the bag, else a file or a built-in; "/x" that is neither is a topic
        # typo, answered with the bag's topics.
        ref = args.reference
        if ref in ros.bag_topics(log_path) or (ref.startswith("/") and not Path(ref).exists()):
            return pose_log, ros.load_bag_reference(log_path, ref, params, speed=args.speed)
    else:
        if args.topic is not None or args.frames is not None:
            raise ConfigError(f"--topic/--frames apply to ROS 2 bags; --log {log_path} is a "
                              "file (a bag is a folder or a .mcap/.db3 file)")
        pose_log = load_pose_log(log_path, sort=args.sort)
    return pose_log, load_trajectory(args.reference, params, speed=args.speed)
