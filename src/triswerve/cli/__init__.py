"""The ``triswerve`` command: a thin layer over the Python API.

Each sub-command lives in its own module of this package and exposes ``COMMAND``
(its name), ``HELP`` (one line), ``ORDER`` (position in ``--help``) and
``register(parser)``, which adds its arguments and sets ``func``.  Heavy imports happen
inside ``func`` so that ``triswerve --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from triswerve import __version__
from triswerve.cli.exits import EXIT_BAD_INPUT, EXIT_INTERRUPTED, HANDLED, exit_status


def _command_modules() -> list:
    mods = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_") or info.name in ("common", "exits"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "COMMAND"):
            mods.append(mod)
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.COMMAND))


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 on bad usage already; keep its message to one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = _Parser(
        prog="triswerve",
        description=(
            "Plan, track (MPC / DMPC) and simulate swerve robots; reproduce Xu et al. 2025."
        ),
    )
    parser.add_argument("--version", action="version", version=f"triswerve {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in _command_modules():
        p = sub.add_parser(mod.COMMAND, help=mod.HELP, description=mod.HELP)
        mod.register(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        rc = args.func(args)
    except HANDLED as e:
        print(f"triswerve {args.command}: error: {e}", file=sys.stderr)
        return exit_status(e) or EXIT_BAD_INPUT  # HANDLED holds the table's classes
    except KeyboardInterrupt:
        print(f"triswerve {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
