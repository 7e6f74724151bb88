"""Command-line interface ``uvms-opt``.

Every subcommand lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. :func:`main` installs the SIGINT handler first
(:mod:`uvms_opt.interrupts`), so that an interrupt at any moment ends with one
line and exit 130; errors of the library (:class:`~uvms_opt.exceptions.UvmsError`)
and of the file system are printed as one line on stderr with exit 2, never
as a traceback. Exit statuses: :data:`EXIT_STATUS_HELP`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence

from .. import interrupts

__all__ = ["EXIT_BAD_INPUT", "EXIT_DEGRADED", "EXIT_INTERRUPTED", "EXIT_OK", "build_parser", "main"]

EXIT_OK = 0
"""Done; every run ``ok``."""
EXIT_DEGRADED = 1
"""Done (files written), but a run or the plan is ``degraded`` or ``diverged``."""
EXIT_BAD_INPUT = 2
"""Bad input or an output that cannot be written: one line on stderr, nothing written."""
EXIT_INTERRUPTED = interrupts.EXIT_INTERRUPTED
"""SIGINT: one line on stderr; ``--out`` as it was before the command."""

_PROG = "uvms-opt"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uvms-opt`` with every subcommand."""
    from .. import __version__
    from . import (
        bench_cmd,
        campaign_cmd,
        compare_cmd,
        model_cmd,
        plan_cmd,
        report_cmd,
        simulate_cmd,
    )
    from .common import EXIT_STATUS_HELP

    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="Motion planning and coordinated control of underwater "
        "vehicle-manipulator systems.",
        epilog=EXIT_STATUS_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uvms-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in (model_cmd, plan_cmd, simulate_cmd, compare_cmd, campaign_cmd, report_cmd,
                    bench_cmd):  # fmt: skip
        command.add_parser(sub)
    return parser


def _interrupted() -> int:
    print(f"{_PROG}: interrupted", file=sys.stderr, flush=True)
    return EXIT_INTERRUPTED


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (:data:`EXIT_OK` … :data:`EXIT_INTERRUPTED`)."""
    mine = interrupts.install(_PROG)  # first: SIGINT from here on is a request, honoured safely
    try:
        try:
            code = _main(argv)
        except KeyboardInterrupt:
            return _interrupted()
        if interrupts.requested():  # arrived after the last safe point: never exit 0 on it
            return _interrupted()
        return code
    finally:
        if mine:  # called from Python (not the console script): put the handler back
            interrupts.restore()


def _main(argv: Sequence[str] | None) -> int:
    from ..exceptions import UvmsError

    interrupts.check()
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(args_list)
    if args.command is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    args.command_line = shlex.join([_PROG, *args_list])
    interrupts.check()
    try:
        return int(args.run(args))
    except UvmsError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # the file system: a full disk, a folder removed under the run
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{_PROG}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_BAD_INPUT
