"""``triswerve animate``: a GIF / MP4 of a run log (top-down matplotlib, or MuJoCo 3-D)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from triswerve.cli.common import add_robot_argument, robot_from_args
from triswerve.cli.progress import progress_printer

COMMAND = "animate"
HELP = "animate a run log (footprint, steering angles, reference) as a GIF or MP4"
ORDER = 45


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", type=Path, metavar="LOG.csv",
                        help="run log CSV (the log.csv 'triswerve track' writes, or any CSV with "
                             "t,x,y,theta and optionally delta_act_1..N)")
    parser.add_argument("--reference", default=None, metavar="NAME|FILE.csv",
                        help="reference drawn under the robot: a built-in trajectory or a CSV "
                             "(default: the log's x_ref,y_ref columns when present)")
    add_robot_argument(parser)
    parser.add_argument("--out", type=Path, required=True, metavar="FILE.gif|FILE.mp4",
                        help="output animation (MP4 needs the imageio-ffmpeg package)")
    parser.add_argument("--renderer", choices=("matplotlib", "mujoco"), default="matplotlib",
                        help="top-down 2-D drawing, or MuJoCo offscreen 3-D replay "
                             "(needs an OpenGL backend: MUJOCO_GL=egl or osmesa)")
    parser.add_argument("--camera", choices=("follow", "overview"), default="follow",
                        help="MuJoCo camera: follow the robot, or the whole run top-down")
    parser.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed, x real time (default 1; raised if the clip would "
                             "exceed --max-frames)")
    parser.add_argument("--max-frames", type=int, default=None,
                        help="frame cap (default 400, MuJoCo: 600 for MP4 and 300 for GIF, "
                             "whose frames are held in memory)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from triswerve.errors import ConfigError
    from triswerve.outputs import check_output_file

    if not (args.fps > 0 and args.speed > 0
            and (args.max_frames is None or args.max_frames >= 2)):
        raise ConfigError("--fps and --speed must be > 0 and --max-frames >= 2, got "
                          f"{args.fps}, {args.speed}, {args.max_frames}")
    from triswerve.analysis.animate import animate_run, load_track
    from triswerve.analysis.video import check_video_suffix, render_video

    check_video_suffix(args.out)  # fail before any work
    check_output_file(args.out, "--out")
    params = robot_from_args(args)
    track = load_track(args.log)
    reference = None
    if args.reference is not None:
        from triswerve.reference import load_trajectory

        reference = load_trajectory(args.reference, params).states[:, :2]
    progress = progress_printer("animate")
    if args.renderer == "mujoco":
        render_video(track, params, args.out, reference=reference, fps=args.fps,
                     speed=args.speed, camera=args.camera, max_frames=args.max_frames,
                     progress=progress)
    else:
        animate_run(track, params, args.out, reference=reference, fps=args.fps,
                    speed=args.speed, max_frames=args.max_frames or 400, progress=progress)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
