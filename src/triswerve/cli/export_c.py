"""``triswerve export-c``: write the tracker step as a C99 float32 library."""

from __future__ import annotations

import argparse
import sys

from triswerve.cli.common import CONTROLLERS, add_out_argument, add_robot_argument
from triswerve.types import DEFAULT_DT

COMMAND = "export-c"
HELP = "write the tracker step (body model, DMPC or MPC) as a C99 float32 library"
ORDER = 85


def register(parser: argparse.ArgumentParser) -> None:
    add_robot_argument(parser)
    parser.add_argument("--config", default=None, metavar="FILE.toml",
                        help="run TOML whose [tracker] table sets the controller's weights, "
                             "horizons and limits (default: the defaults)")
    parser.add_argument("--controller", choices=CONTROLLERS, default="dmpc",
                        help="dmpc (curvature-adaptive horizon, default) or mpc (fixed "
                             "tracker.prediction_horizon)")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, metavar="SECONDS",
                        help=f"control period [s] (default {DEFAULT_DT:g})")
    add_out_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from triswerve.cli.common import robot_from_args
    from triswerve.config import load_run_config
    from triswerve.export import ExportSpec, export_c

    spec = ExportSpec(robot_from_args(args), load_run_config(args.config).tracker,
                      controller=args.controller, dt=args.dt)
    files = export_c(spec, args.out)
    np_min, np_max = spec.np_range
    print(f"wrote {len(files)} files to {args.out} (Np {np_min}..{np_max}, Nc <= "
          f"{spec.nc_max}, {spec.params.n_modules} modules); build with make",
          file=sys.stderr)
    return 0
