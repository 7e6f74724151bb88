"""Command-line interface ``uvms-opt``.

Every subcommand lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. Errors of the library (:class:`~uvms_opt.exceptions.UvmsError`)
are printed as one line on stderr with exit status 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..exceptions import UvmsError
from . import bench_cmd, campaign_cmd, compare_cmd, model_cmd, plan_cmd, report_cmd, simulate_cmd

__all__ = ["build_parser", "main"]

_COMMANDS = (
    model_cmd, plan_cmd, simulate_cmd, compare_cmd, campaign_cmd, report_cmd, bench_cmd,
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uvms-opt`` with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="uvms-opt",
        description="Motion planning and coordinated control of underwater "
        "vehicle-manipulator systems.",
    )
    parser.add_argument("--version", action="version", version=f"uvms-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in _COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.run(args))
    except UvmsError as exc:
        print(f"uvms-opt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uvms-opt: interrupted", file=sys.stderr)
        return 130
