"""``triswerve benchmark``: time the hot paths, print a table, write JSON."""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from triswerve.cli.progress import progress_printer
from triswerve.errors import ConfigError
from triswerve.io import write_json
from triswerve.outputs import check_output_file

COMMAND = "benchmark"
HELP = ("time controllers, planners, the physics loop, evaluate on a bag or the C step on an "
        "emulated MCU; print a table and write JSON")
ORDER = 90

# Each benchmark module defines run_benchmark(*, quick, progress) -> dict and
# format_table(result) -> str.
BENCHMARKS = {
    "control": "triswerve.benchmarks.control",
    "planning": "triswerve.benchmarks.planning",
    "mujoco": "triswerve.benchmarks.mujoco",
    "bag": "triswerve.benchmarks.bag",
    "mcu": "triswerve.benchmarks.mcu",
}


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="what to time")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="where to write the results (default: benchmark-NAME.json)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = args.out or Path(f"benchmark-{args.name}.json")
    check_output_file(out, "--out")
    try:
        mod = importlib.import_module(BENCHMARKS[args.name])
    except ModuleNotFoundError as e:
        raise ConfigError(f"benchmark '{args.name}' is not available: {e}") from None
    result = mod.run_benchmark(quick=args.quick, progress=progress_printer(args.name))
    print(mod.format_table(result))
    write_json(out, result)
    print(f"wrote {out}", file=sys.stderr)
    return 0
