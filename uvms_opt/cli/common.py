"""What the subcommands share: the output folder checked before computing, the parts' help.

Every subcommand checks its ``--out`` first (:func:`output_folder`), so that a
folder that cannot be written fails at once, with one line and nothing
written, instead of after the computation. The help lists what the
registries hold (:data:`REGISTRIES_HELP`), imported only when help is printed.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..exceptions import ConfigError

__all__ = [
    "PAPER_METHODS_HELP",
    "PLANNERS_HELP",
    "REGISTRIES_HELP",
    "HelpFormatter",
    "output_folder",
    "registries_help",
]

REGISTRIES_HELP = "{registries}"
"""Placeholder in an epilog, replaced by :func:`registries_help` when help is printed."""
PLANNERS_HELP = "{planners}"
"""Placeholder for the planners alone."""
PAPER_METHODS_HELP = "{paper_methods}"
"""Placeholder for ``uvms-opt compare``'s default methods."""


def output_folder(
    value: str | os.PathLike[str], files: Iterable[str] = (), folders: Iterable[str] = ()
) -> Path:
    """``value`` as the output folder, checked to be writable; nothing is created.

    Parameters
    ----------
    value
        The ``--out`` argument: an existing folder, or a path whose nearest
        existing ancestor is a writable folder.
    files, folders
        Names inside it that will be written as files or folders: one that
        exists as the other kind is an error.

    Raises
    ------
    ConfigError
        Field ``out``, one line: what is wrong with the path.
    """
    out = Path(value)
    if out.exists() and not out.is_dir():
        raise ConfigError("out", f"{str(out)!r} exists and is not a folder")
    base = out
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if not base.is_dir():
        raise ConfigError("out", f"{str(out)!r} cannot be made: {str(base)!r} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError("out", f"{str(out)!r} cannot be written: no permission in {str(base)!r}")
    try:  # what the permission bits do not tell (a read-only file system, /proc)
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        raise ConfigError("out", f"{str(out)!r} cannot be written: {exc.strerror}") from None
    for name in files:
        if (out / name).is_dir():
            raise ConfigError("out", f"{str(out / name)!r} is a folder; a file is written there")
    for name in folders:
        p = out / name
        if p.exists() and not p.is_dir():
            raise ConfigError("out", f"{str(p)!r} is not a folder; a folder is written there")
    return out


def registries_help() -> str:
    """The planners, controllers, estimators and allocators by name, one line each."""
    from ..control.config import CONTROLLERS
    from ..sim.components import ALLOCATORS, ESTIMATORS, PLANNERS

    parts = []
    for title, reg in (
        ("planners", PLANNERS), ("controllers", CONTROLLERS),
        ("estimators", ESTIMATORS), ("allocators", ALLOCATORS),
    ):  # fmt: skip
        parts.append(f"{title}:\n{reg.help()}")
    return "\n\n".join(parts)


def _planners_help() -> str:
    from ..sim.components import PLANNERS

    return f"planners:\n{PLANNERS.help()}"


def _paper_methods_help() -> str:
    from ..sim.compare import PAPER_METHODS

    return ",".join(PAPER_METHODS)


_LAZY = {
    REGISTRIES_HELP: registries_help,
    PLANNERS_HELP: _planners_help,
    PAPER_METHODS_HELP: _paper_methods_help,
}


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and epilog's lines; fills the placeholders when help is printed.

    The placeholders (:data:`REGISTRIES_HELP`, :data:`PLANNERS_HELP`,
    :data:`PAPER_METHODS_HELP`) import the registries only then, so that a
    command that fails on its arguments does not pay for them.
    """

    def add_text(self, text: str | None) -> None:  # noqa: D102
        if text:
            for key, fill in _LAZY.items():
                if key in text:
                    text = text.replace(key, fill())
        super().add_text(text)
