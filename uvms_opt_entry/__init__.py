"""The ``uvms-opt`` console script: SIGINT is a request from its first line on.

Importing :mod:`uvms_opt` (numpy, numba) takes about half a second, and a
package's ``__init__`` runs before any of its modules: an interrupt then, under
Python's default handler, is a ``KeyboardInterrupt`` traceback. This module,
outside the package, imports only :mod:`signal` before it takes SIGINT over;
it then imports the package, hands a pending interrupt to
:mod:`uvms_opt.interrupts` and runs :func:`uvms_opt.cli.main`.
"""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType
from typing import NoReturn

__all__ = ["main"]

_pending = False


def _early(signum: int, frame: FrameType | None) -> None:
    global _pending
    _pending = True


#: Commands whose ``--out`` is an output set (:class:`uvms_opt.outputs.OutputFolder`);
#: ``campaign`` has a resumable folder of its own, checked by its command.
_OUTPUT_SET_COMMANDS = ("plan", "simulate", "compare", "report", "bench")


def _check_out_early(argv: list[str]) -> str | None:
    """The one-line error of a bad ``--out``, or None (fine, absent, or not an output set).

    Only :mod:`uvms_opt.outputs` is imported (no numpy, no numba), so a bad
    folder fails in tens of milliseconds; the command checks it again with the
    names it will write.
    """
    if not argv or argv[0] not in _OUTPUT_SET_COMMANDS or "-h" in argv or "--help" in argv:
        return None
    value = None
    for i, arg in enumerate(argv):
        if arg == "--out" and i + 1 < len(argv):
            value = argv[i + 1]
        elif arg.startswith("--out="):
            value = arg.split("=", 1)[1]
    if value is None:
        return None
    from uvms_opt.exceptions import UvmsError
    from uvms_opt.outputs import OutputFolder

    try:
        OutputFolder(value)
    except UvmsError as exc:
        return str(exc)
    return None


def main() -> NoReturn:
    """Run ``uvms-opt`` with SIGINT handled from the start; the process ends here.

    The exit skips the interpreter's finalization (``os._exit`` after the
    output is flushed): Python puts back the default SIGINT handler there,
    and an interrupt in those last moments would kill the process with a
    signal instead of exit 130. SIGINT is blocked for the final check, so an
    interrupt either arrives before it (exit 130) or after the exit status
    is decided (the command had finished; it is then dropped).
    """
    signal.signal(signal.SIGINT, _early)
    early = _check_out_early(sys.argv[1:])
    if early is not None:  # a bad --out: said before numpy and numba are imported
        print(f"uvms-opt: error: {early}", file=sys.stderr)
        sys.stderr.flush()
        os._exit(2)
    from uvms_opt import interrupts
    from uvms_opt.cli import main as cli_main

    interrupts.install()  # from here on the package's handler records SIGINT
    if _pending:  # one that arrived during the imports
        interrupts.request()
    try:
        code = cli_main()
    except SystemExit as exc:  # argparse: --help, --version, a usage error
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        if exc.code is not None and not isinstance(exc.code, int):
            print(exc.code, file=sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to say
            pass
    pending = False
    if hasattr(signal, "pthread_sigmask"):  # from here on a SIGINT waits: the decision is final
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        pending = signal.SIGINT in signal.sigpending()
    if (interrupts.requested() or pending) and code != interrupts.EXIT_INTERRUPTED:
        os.write(2, b"uvms-opt: interrupted\n")  # after the last safe point
        code = interrupts.EXIT_INTERRUPTED
    os._exit(code)
