"""``uvms-opt compare``: the paper's comparison on the line, the circle, or both."""

from __future__ import annotations

import argparse
from typing import Any

from .common import (
    EXIT_STATUS_HELP,
    PAPER_METHODS_HELP,
    REGISTRIES_HELP,
    HelpFormatter,
    output_folder,
    progress_line,
)

__all__ = ["add_parser", "run"]

_KINDS = ("paths", "errors", "effort", "actuators")


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "compare",
        help="the paper's comparison (Table 6, Figures 6-13)",
        description="Run several methods on one or every shipped scenario; write\n"
        "comparison.json, comparison.md, the figures and each run (runs/).",
        epilog=f"Default --methods: {PAPER_METHODS_HELP}\n\n"
        "A method is <controller>_<planner>[_<allocator>] (estimator: ekf) of:\n\n"
        + REGISTRIES_HELP
        + "\n\n"
        + EXIT_STATUS_HELP,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--scenario", default="all",
        help="line, circle, tight, fault, all (the four), or a scenario TOML path",
    )  # fmt: skip
    p.add_argument(
        "--methods",
        help="comma-separated <controller>_<planner>[_<allocator>] names (default below)",
    )  # fmt: skip
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder, written as one set (replaced whole when complete)",
    )  # fmt: skip
    p.add_argument("--no-series", action="store_true", help="skip the per-run Parquet files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Compare, then write ``comparison.json``, ``comparison.md``, figures and the runs."""
    files = ["comparison.json", "comparison.md"]
    out = output_folder(args.out, files, args.command_line)  # before anything runs
    from .. import interrupts
    from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
    from ..planning.config import SCENARIOS
    from ..sim import load
    from ..sim.compare import PAPER_METHODS, compare, markdown, parse_method
    from ..sim.figures import actuators_png, effort_png, errors_png, paths_png
    from ..sim.result import SimulationResult
    from ..sim.storage import run_files, save_run

    names = list(SCENARIOS) if args.scenario == "all" else [args.scenario]
    scenarios = [load(n) for n in names]  # validated before anything runs or is written
    text = args.methods if args.methods is not None else ",".join(PAPER_METHODS)
    methods = [m.strip() for m in text.split(",") if m.strip()]
    if not methods:
        from ..exceptions import ParameterError

        raise ParameterError(
            "methods", f"expected one or more comma-separated method names, got {text!r}"
        )
    for m in methods:
        parse_method(m)
    out.expect(f"{s.name}_{k}.png" for s in scenarios for k in _KINDS)
    if not args.no_series:
        out.expect(f"runs/{f}" for s in scenarios for m in methods for f in run_files(s, m))
    runs: dict[str, dict[str, SimulationResult]] = {}

    with out:  # staged (each run as it ends), then put in place as one set

        def keep(res: SimulationResult) -> None:
            runs.setdefault(res.scenario, {})[res.method] = res
            if not args.no_series:
                save_run(res, out.path("runs"))

        result = compare(scenarios, methods, progress=progress_line, keep=keep)
        figures = {"paths": paths_png, "errors": errors_png, "effort": effort_png,
                   "actuators": actuators_png}  # fmt: skip
        for name, by_method in runs.items():
            for kind in _KINDS:
                interrupts.check()
                png = figures[kind](by_method, f"{name}: {kind}")
                atomic_write_bytes(out.path(f"{name}_{kind}.png"), png)
        atomic_write_json(out.path("comparison.json"), result)
        atomic_write_text(out.path("comparison.md"), markdown(result))
    print(markdown(result))
    t = out.target
    print(f"wrote {t / 'comparison.json'}, {t / 'comparison.md'}, the figures (manifest.json)")
    bad = [
        f"{sc}/{m}: {st}"
        for sc, e in result["scenarios"].items()
        for m, st in e["status"].items()
        if st != "ok"
    ]
    if bad:
        print(f"{len(bad)} run(s) not ok:", *bad, sep="\n  ")
    return 1 if bad else 0
