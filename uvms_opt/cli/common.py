"""What the subcommands share: the output folder checked before computing, the parts' help.

Every subcommand checks its ``--out`` first (:func:`output_folder`, an
:class:`~uvms_opt.outputs.OutputFolder`): a folder that cannot be written, or
that holds files no earlier run's manifest lists, fails at once with one line
and nothing written, instead of after the computation; the names it will write
are checked next (``expect``), then the work runs and the files are staged
and put in place as one set. The help lists what the registries hold
(:data:`REGISTRIES_HELP`), imported only when help is printed.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable

from .. import interrupts
from ..outputs import OutputFolder

__all__ = [
    "EXIT_STATUS_HELP",
    "PAPER_METHODS_HELP",
    "PLANNERS_HELP",
    "REGISTRIES_HELP",
    "SIM_METHODS_HELP",
    "TRAJECTORIES_HELP",
    "HelpFormatter",
    "output_folder",
    "progress_line",
    "registries_help",
]

REGISTRIES_HELP = "{registries}"
"""Placeholder in an epilog, replaced by :func:`registries_help` when help is printed."""
PLANNERS_HELP = "{planners}"
"""Placeholder for the planners alone."""
PAPER_METHODS_HELP = "{paper_methods}"
"""Placeholder for ``uvms-opt compare``'s default methods."""
SIM_METHODS_HELP = "{sim_methods}"
"""Placeholder for ``uvms-opt bench sim``'s methods."""
TRAJECTORIES_HELP = "{trajectories}"
"""Placeholder for the trajectory kinds a scenario's ``[trajectory] kind`` may name."""

EXIT_STATUS_HELP = (
    "exit status: 0 done, every run ok; 1 done, but a run (or the plan) degraded or\n"
    "diverged (its files are written; the message says why); 2 bad input or an output\n"
    "that cannot be written (one line on stderr, nothing written); 130 interrupted\n"
    "(SIGINT: one line, --out left as it was)."
)
"""The exit statuses, as every subcommand's help states them."""


def output_folder(
    value: str | os.PathLike[str], files: Iterable[str] = (), command: str = ""
) -> OutputFolder:
    """``value`` as the output folder, checked; nothing is created before the ``with`` block.

    Parameters
    ----------
    value
        The ``--out`` argument (:class:`~uvms_opt.outputs.OutputFolder`).
    files
        Names inside it that will be written (more can be added with ``expect``).
    command
        The command line, for the manifest.

    Raises
    ------
    ConfigError
        Field ``out``, one line: what is wrong with the path.
    """
    out = OutputFolder(value, command=command)
    out.expect(files)
    return out


def progress_line(line: str) -> None:
    """Print a progress line; a safe point for an interrupt (:mod:`uvms_opt.interrupts`)."""
    interrupts.check()
    print(line, flush=True)


def registries_help() -> str:
    """The planners, controllers, estimators, allocators and trajectory kinds, one line each."""
    from ..control.config import CONTROLLERS
    from ..sim.components import ALLOCATORS, ESTIMATORS, PLANNERS

    parts = []
    for title, reg in (
        ("planners", PLANNERS), ("controllers", CONTROLLERS),
        ("estimators", ESTIMATORS), ("allocators", ALLOCATORS),
    ):  # fmt: skip
        parts.append(f"{title}:\n{reg.help()}")
    return "\n\n".join([*parts, _trajectories_help()])


def _planners_help() -> str:
    from ..sim.components import PLANNERS

    return f"planners:\n{PLANNERS.help()}"


def _trajectories_help() -> str:
    from ..planning.trajectories import TRAJECTORY_KINDS

    return f"trajectory kinds ([trajectory] kind = ...):\n{TRAJECTORY_KINDS.help()}"


def _paper_methods_help() -> str:
    from ..sim.compare import PAPER_METHODS

    return ",".join(PAPER_METHODS)


def _sim_methods_help() -> str:
    from ..bench.components import SIM_METHODS

    return ", ".join(SIM_METHODS)


_LAZY = {
    REGISTRIES_HELP: registries_help,
    PLANNERS_HELP: _planners_help,
    PAPER_METHODS_HELP: _paper_methods_help,
    TRAJECTORIES_HELP: _trajectories_help,
    SIM_METHODS_HELP: _sim_methods_help,
}


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and epilog's lines; fills the placeholders when help is printed.

    The placeholders (:data:`REGISTRIES_HELP`, :data:`PLANNERS_HELP`,
    :data:`PAPER_METHODS_HELP`, :data:`TRAJECTORIES_HELP`,
    :data:`SIM_METHODS_HELP`) import the
    registries only then, so that a
    command that fails on its arguments does not pay for them.
    """

    def add_text(self, text: str | None) -> None:  # noqa: D102
        if text:
            for key, fill in _LAZY.items():
                if key in text:
                    text = text.replace(key, fill())
        super().add_text(text)
