"""Arguments and helpers shared by several sub-commands."""

from __future__ import annotations

import argparse
import math
from contextlib import AbstractContextManager
from pathlib import Path

from triswerve.errors import ConfigError
from triswerve.outputs import output_folder
from triswerve.robot.params import BUILTIN_ROBOTS, RobotParams, load_robot
from triswerve.sim.factory import plant_names
from triswerve.sim.health import DEFAULT_MAX_DEVIATION_M
from triswerve.types import DEFAULT_DT


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    """``--robot NAME|FILE.toml`` (default: the paper's robot)."""
    parser.add_argument(
        "--robot",
        default="paper",
        metavar="NAME|FILE.toml",
        help=(
            f"robot: a built-in ({', '.join(BUILTIN_ROBOTS)}) or a robot TOML file "
            "(default: paper)"
        ),
    )


def add_footprint_argument(parser: argparse.ArgumentParser) -> None:
    """``--footprint "[[x, y], ...]"``: a Nav2 footprint string replacing the robot's."""
    parser.add_argument(
        "--footprint", default=None, metavar="[[X,Y],...]",
        help="the robot's footprint as a Nav2 footprint string (convex polygon in the body "
             "frame [m]; default: the robot's own)")


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The robot named by ``--robot`` (with ``--footprint``'s polygon, where given)."""
    robot = load_robot(args.robot)
    text = getattr(args, "footprint", None)
    if text is None:
        return robot
    from dataclasses import replace

    from triswerve.planning.grid import parse_footprint

    fp = parse_footprint(text, "--footprint")
    try:
        return replace(robot, footprint=fp)
    except ConfigError as e:
        raise ConfigError(f"--footprint: {e}") from None


def add_out_argument(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """``--out DIR``: where the command writes its files."""
    parser.add_argument(
        "--out",
        type=Path,
        required=required,
        metavar="DIR",
        help="output folder (created if missing; a results folder of an earlier run "
             "is replaced as a whole, any other non-empty folder needs --force)",
    )
    parser.add_argument("--force", action="store_true",
                        help="replace --out even if it holds files triswerve did not write")


def out_folder(args: argparse.Namespace) -> AbstractContextManager[Path]:
    """The temporary folder the command writes into; it replaces ``--out`` when the
    command succeeds (:func:`triswerve.outputs.output_folder`)."""
    return output_folder(args.out, force=args.force)


CONTROLLERS = ("dmpc", "mpc")
"""Tracker names the commands accept."""
PLANT_NAMES = plant_names()
"""Simulated plants the commands accept: the plant registry's names at import."""


MAX_CONTROL_PERIOD_S = 1.0
"""Longest ``--dt`` of a tracking run [s]: a tracker that steps less often than 1 Hz is
not tracking (and a period in ms given as s is caught)."""


def add_tracking_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of one tracking run that ``track`` and ``navigate`` share:
    ``--controller``, ``--horizon``, ``--model``, ``--plant``, ``--seed``, ``--config``,
    ``--dt``, ``--max-deviation`` (checked by :func:`check_tracking_arguments`)."""
    parser.add_argument("--controller", choices=CONTROLLERS, default="dmpc",
                        help="dmpc (curvature-adaptive horizon) or mpc (fixed horizon); "
                             "default dmpc")
    parser.add_argument("--horizon", type=int, default=None, metavar="N",
                        help="prediction horizon Np of mpc [steps] (default: the config's)")
    parser.add_argument("--model", choices=("body", "module"), default=None,
                        help="control model: body twist or module speeds/angles "
                             "(default: the config's, body)")
    parser.add_argument("--plant", choices=plant_names(), default="actuated",
                        help="simulated robot (default actuated: lags, limits, latency, noise)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the plant's noise generator (default 0)")
    parser.add_argument("--config", type=Path, default=None, metavar="FILE.toml",
                        help="run config with [tracker], [plant], [faults] tables (docs/config.md)")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, metavar="S",
                        help="control period [s]: the reference is sampled at it (a "
                             "time-stamped CSV is resampled) and the plant and tracker step "
                             f"at it (default {DEFAULT_DT:g}, at most "
                             f"{MAX_CONTROL_PERIOD_S:g})")
    parser.add_argument("--max-deviation", type=float, default=DEFAULT_MAX_DEVIATION_M,
                        metavar="M",
                        help="divergence threshold [m]: the run fails (exit 4) when the robot "
                             "gets this much further from the reference than it started "
                             f"(default {DEFAULT_MAX_DEVIATION_M:g})")


def check_positive(value: float | None, name: str, unit: str) -> None:
    """A ConfigError naming ``name`` unless ``value`` is None or a positive finite number."""
    if value is not None and not (value > 0 and math.isfinite(value)):
        raise ConfigError(f"{name}: expected a positive number [{unit}], got {value}")


def check_tracking_arguments(args: argparse.Namespace) -> None:
    """Check the options of :func:`add_tracking_arguments` (and ``--speed``, which both
    commands take with their own help), before any work is done."""
    if args.horizon is not None and args.horizon < 1:
        raise ConfigError(f"--horizon: expected an integer >= 1, got {args.horizon}")
    check_positive(args.speed, "--speed", "m/s")
    check_positive(args.dt, "--dt", "s")
    if args.dt > MAX_CONTROL_PERIOD_S:
        raise ConfigError(f"--dt: expected a control period <= {MAX_CONTROL_PERIOD_S:g} s, "
                          f"got {args.dt:g} (is it in seconds?)")
    check_positive(args.max_deviation, "--max-deviation", "m")
    check_seed(args.seed)


def check_seed(seed: int) -> None:
    """A ConfigError unless ``seed`` is an integer numpy's generators accept (0..2^63-1)."""
    if not 0 <= seed < 2**63:
        raise ConfigError(f"--seed: expected an integer in 0..2^63-1, got {seed}")


def parse_floats(text: str, count: int, name: str) -> tuple[float, ...]:
    """Parse ``"a,b,c"`` into ``count`` floats, or raise a ConfigError naming ``name``."""
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != count or not all(v == v and abs(v) != float("inf") for v in vals):
        raise ConfigError(f"{name}: expected {count} comma-separated finite numbers, got '{text}'")
    return vals
