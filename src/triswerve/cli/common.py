"""Arguments and helpers shared by several sub-commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from triswerve.errors import ConfigError
from triswerve.robot.params import BUILTIN_ROBOTS, RobotParams, load_robot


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


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The robot named by ``--robot``."""
    return load_robot(args.robot)


def add_out_argument(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """``--out DIR``: where the command writes its files."""
    parser.add_argument(
        "--out",
        type=Path,
        required=required,
        metavar="DIR",
        help="output folder (created if missing)",
    )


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


def progress_printer(label: str):
    """A progress callback ``(done, total, what)`` that rewrites one stderr line."""

    def report(done: int, total: int, what: str) -> None:
        end = "\n" if done >= total else ""
        print(f"\r{label}: {done}/{total} {what}\033[K", end=end, file=sys.stderr, flush=True)

    return report
