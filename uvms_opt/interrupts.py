"""SIGINT as a request, honoured at safe points.

A ``KeyboardInterrupt`` raised at an arbitrary moment can land inside a
numba-compiled call or a C extension, which cannot be interrupted mid-call:
the result is a ``SystemError`` traceback, a lost interrupt, or an abort. The
command line therefore installs :func:`install` first: the handler only sets a
flag, and the library checks it between control periods, runs, figures and
files (:func:`check`, which raises ``KeyboardInterrupt`` there). A second
SIGINT while the first waits for a safe point ends the process at once
(exit 130, one line), except inside :func:`critical` (an output folder being
put in place), where it waits too. Without :func:`install` (the library used
from Python) nothing changes: SIGINT raises ``KeyboardInterrupt`` as usual and
:func:`check` does nothing.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["EXIT_INTERRUPTED", "check", "critical", "install", "request", "requested", "restore"]

EXIT_INTERRUPTED = 130
"""Exit status of an interrupted command (128 + SIGINT, what a shell reports)."""


class _State:
    requested = False
    critical = 0
    line = b"interrupted\n"
    previous: object = None
    installed = False


_state = _State()


def _handler(signum: int, frame: FrameType | None) -> None:
    if _state.requested and _state.critical == 0:
        os.write(2, _state.line)  # the one line; the process ends here
        os._exit(EXIT_INTERRUPTED)
    _state.requested = True


def install(prog: str = "uvms-opt") -> bool:
    """Make SIGINT set the flag instead of raising (main thread only; idempotent).

    ``prog`` prefixes the line printed when a second SIGINT ends the process.
    Returns True if this call installed the handler (False: it already was,
    or this is not the main thread).
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    _state.line = f"{prog}: interrupted\n".encode()
    if _state.installed:
        return False
    _state.previous = signal.signal(signal.SIGINT, _handler)
    _state.installed = True
    return True


def restore() -> None:
    """Put back the SIGINT handler :func:`install` replaced and clear the flag."""
    if _state.installed and threading.current_thread() is threading.main_thread():
        previous = _state.previous
        signal.signal(signal.SIGINT, previous if callable(previous) else signal.default_int_handler)
        _state.installed = False
    _state.requested = False


def request() -> None:
    """Record an interrupt (one received before :func:`install`, by the entry point)."""
    _state.requested = True


def requested() -> bool:
    """True if SIGINT arrived since :func:`install`."""
    return _state.requested


def check() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT arrived: call it where stopping is safe."""
    if _state.requested:
        raise KeyboardInterrupt


@contextmanager
def critical() -> Iterator[None]:
    """A section that a second SIGINT does not cut short (it is recorded, as the first)."""
    _state.critical += 1
    try:
        yield
    finally:
        _state.critical -= 1
