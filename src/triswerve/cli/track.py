"""``triswerve track``: close the loop on a simulated robot; write summary, log and figure."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from triswerve.cli.common import (
    add_out_argument,
    add_robot_argument,
    add_tracking_arguments,
    check_tracking_arguments,
    out_folder,
    parse_floats,
    robot_from_args,
)
from triswerve.cli.exits import EXIT_UNHEALTHY
from triswerve.cli.exports import add_export_arguments, check_export_arguments, write_run_exports
from triswerve.cli.progress import progress_printer

COMMAND = "track"
HELP = "track a trajectory with MPC / DMPC on a simulated robot; write summary, log, figure"
ORDER = 20


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trajectory", required=True, metavar="NAME|FILE.csv",
                        help="a built-in (straight, circle, figure-eight, complex) or a CSV file")
    add_tracking_arguments(parser)
    parser.add_argument("--initial-offset", default="0,0,0", metavar="DX,DY,DTHETA",
                        help="start-pose offset from the reference start [m, m, rad], "
                             "dx forward / dy left in the reference start frame (default 0,0,0)")
    parser.add_argument("--offset-frame", choices=("reference", "world"), default="reference",
                        help="frame of DX,DY: the reference start pose's (default) or {W}")
    parser.add_argument("--speed", type=float, default=None, metavar="V",
                        help="cap on the reference's body speed [m/s]")
    parser.add_argument("--fault", action="append", default=None, metavar="NAME[:FIELD=V,...]",
                        help="inject a fault into the actuated / mujoco plant (repeatable): "
                             "low_friction, slow_steering, stuck_module, pose_dropout, "
                             "noise_burst, payload, safety (the watchdogs' settings); e.g. "
                             "stuck_module:module=1,angle=0.5,start=1 (see docs/config.md)")
    parser.add_argument("--retime", action="store_true",
                        help="time-stamped CSV: drop its times and time its poses within the "
                             "robot's limits (without it, a file beyond them is refused)")
    parser.add_argument("--video", type=Path, default=None, metavar="FILE.mp4|FILE.gif",
                        help="also render the run offscreen with MuJoCo (needs an OpenGL "
                             "backend; skipped with a one-line note when there is none)")
    add_export_arguments(parser)
    add_robot_argument(parser)
    add_out_argument(parser)
    parser.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> tuple[float, float, float]:
    offset = parse_floats(args.initial_offset, 3, "--initial-offset")
    check_tracking_arguments(args)
    check_export_arguments(args)
    return offset  # type: ignore[return-value]


def run(args: argparse.Namespace) -> int:
    from triswerve.analysis.plots import plot_tracking, run_events
    from triswerve.config import load_run_config
    from triswerve.io import write_json
    from triswerve.outputs import check_output_file, published
    from triswerve.reference import load_trajectory
    from triswerve.sim.faults import FaultConfig
    from triswerve.tracking import track
    from triswerve.validation import is_real

    offset = _check_args(args)
    if args.video is not None:
        from triswerve.analysis.video import check_video_suffix

        check_video_suffix(args.video)  # a bad name fails before the run, not after
        check_output_file(args.video, "--video")
    params = robot_from_args(args)
    cfg = load_run_config(args.config)
    traj = load_trajectory(args.trajectory, params, speed=args.speed, dt=args.dt,
                           retime=args.retime,
                           progress=progress_printer(f"load {args.trajectory}"))
    out: Path = args.out
    with out_folder(args) as tmp:
        result = track(params, traj, controller=args.controller, plant=args.plant,
                       model=args.model, config=cfg, horizon=args.horizon,
                       faults=FaultConfig.from_cli(args.fault), seed=args.seed,
                       initial_offset=offset, offset_frame=args.offset_frame,
                       max_deviation_m=args.max_deviation,
                       progress=progress_printer(f"track {traj.name}"),
                       meta={"config": str(args.config) if args.config else None})
        summary, log = result.summary, result.log
        write_json(tmp / "summary.json", summary)
        log.to_csv(tmp / "log.csv")
        faults = cfg.faults.merged(FaultConfig.from_cli(args.fault)).faults
        stop = summary.get("safety_stop_time_s")
        plot_tracking(log, traj, tmp / "tracking.png",
                      title=f"{args.controller} ({summary['model']} model) on {args.plant}: "
                            f"{traj.name}",
                      events=run_events(faults, float(stop) if is_real(stop) else None))
        written = [tmp / "summary.json", tmp / "log.csv", tmp / "tracking.png"]
        written += write_run_exports(args, log, traj, params, out=tmp)
        files = published(written, tmp, out)
    print(_format(summary))
    print(f"wrote {', '.join(str(f) for f in files)}", file=sys.stderr)
    if args.video is not None:
        _render_video(args.video, log, params)
    if not result.healthy:
        print(f"triswerve track: run failed: {'; '.join(result.health.reasons)}",
              file=sys.stderr)
        return EXIT_UNHEALTHY
    return 0


def _render_video(path: Path, log: Any, params: Any) -> None:
    """Render the run offscreen; without a GL backend say so in one line and carry on."""
    from triswerve.analysis.animate import track_from_runlog
    from triswerve.analysis.video import VideoUnavailable, render_video

    try:
        render_video(track_from_runlog(log), params, path,
                     progress=progress_printer("video"))
    except VideoUnavailable as e:
        print(f"triswerve track: video skipped: {e}", file=sys.stderr)
        return
    print(f"wrote {path}", file=sys.stderr)


def _format(s: dict[str, Any]) -> str:
    def num(v: Any, fmt: str) -> str:
        return "n/a" if v is None else format(v, fmt)

    return (
        f"{s['controller']} ({s['model']}) on {s['plant']}, {s['trajectory']}, "
        f"{s['steps']} steps:\n"
        f"  lateral  max {1e3 * s['lateral_error_max_m']:.2f} mm, "
        f"RMSE {1e3 * s['lateral_error_rmse_m']:.2f} mm\n"
        f"  heading  max {s['heading_error_max_deg']:.3f} deg, "
        f"RMSE {s['heading_error_rmse_deg']:.3f} deg\n"
        f"  along    max {1e3 * s['along_track_error_max_m']:.2f} mm, "
        f"RMSE {1e3 * s['along_track_error_rmse_m']:.2f} mm\n"
        f"  solve    median {num(s['solve_time_median_us'], '.0f')} us, "
        f"p99 {num(s['solve_time_p99_us'], '.0f')} us; "
        f"horizon {s['horizon_min']}..{s['horizon_max']} "
        f"(mean {num(s['horizon_mean'], '.1f')}); solver failures {s['solver_failures']}\n"
        f"  health   {'healthy' if s['healthy'] else 'FAILED'}; deviation max "
        f"{1e3 * s['max_deviation_m']:.1f} mm; guard {s['guard_activations']} steps, "
        f"constraints active {s['constrained_steps']} steps; step max "
        f"{num(s['step_time_max_us'], '.0f')} us (CPU {num(s['step_cpu_max_us'], '.0f')} us)"
    )
