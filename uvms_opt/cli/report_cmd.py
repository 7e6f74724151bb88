"""``uvms-opt report``: the stability and bandwidth report of a scenario's gains.

docs/model.md §10 has the analysis.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..exceptions import ParameterError
from .common import EXIT_STATUS_HELP, TRAJECTORIES_HELP, HelpFormatter, output_folder

__all__ = ["add_parser", "run"]

_KINDS = ("stability", "bandwidth", "all")


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "report",
        help="stability and bandwidth report (error dynamics, IDC filter, EKF, sampled loop)",
        epilog=f"{TRAJECTORIES_HELP}\n\n{EXIT_STATUS_HELP}",
        formatter_class=HelpFormatter,
    )
    p.add_argument("kind", choices=_KINDS, help="which report")
    p.add_argument(
        "--scenario", default="line",
        help="line, circle, tight, fault, or a scenario TOML path",
    )  # fmt: skip
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder, written as one set (replaced whole when complete)",
    )  # fmt: skip
    p.add_argument(
        "--T-values",
        dest="T_values",
        default="0.05,0.1,0.2,0.4",
        help="comma-separated IDC time constants of the sweep [s] (the scenario's T is added)",
    )
    p.add_argument(
        "--points", type=int, default=20, help="linearization points along the path (2..500)"
    )
    p.add_argument("--duration", type=float, help="shorten the runs to this many seconds")
    p.add_argument(
        "--controller", default="proposed",
        help="proposed (default) or idc: the report analyses the IDC; the planner is c1",
    )  # fmt: skip
    p.set_defaults(run=run)


def _t_values(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ParameterError(
            "T_values", f"expected comma-separated numbers [s], got {text!r}"
        ) from None
    if not values or not all(math.isfinite(v) and 1e-3 <= v <= 100.0 for v in values):
        raise ParameterError("T_values", f"each T must lie in [0.001, 100] s, got {text!r}")
    return values


def run(args: argparse.Namespace) -> int:
    """Analyse, then write ``report.html``, ``report.md``, ``report.json`` and the PNGs."""
    files = ("report.html", "report.md", "report.json")
    out = output_folder(args.out, files, args.command_line)  # before anything is computed
    from ..analysis.report import build_report, check_sizes, write_report
    from ..sim import load

    # everything is validated (and computed) before anything is written
    t_values, n_points = check_sizes(_t_values(args.T_values), args.points)
    if args.controller not in ("proposed", "idc"):
        raise ParameterError(
            "controller", f"expected one of ['proposed', 'idc'], got {args.controller!r}"
        )
    changes: dict[str, Any] = {}
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration > 0.0):
            raise ParameterError("duration", f"must be > 0 [s], got {args.duration}")
        changes["duration"] = args.duration
    scenario = load(args.scenario, changes)
    print(f"analysing {scenario.name} ({args.kind}) ...", flush=True)
    report = build_report(args.kind, scenario, t_values, n_points, args.controller)
    out.expect(report.figures)  # the figures' names, proven inside before anything is written
    with out:  # staged, then put in place as one set
        paths = write_report(report, out.root)
    s = report.data["summary"]
    for key, value in s.items():
        if not isinstance(value, dict):
            print(f"  {key}: {value:.6g}" if isinstance(value, float) else f"  {key}: {value}")
    print(f"wrote {len(paths)} files into {out.target} (report.html, report.md, report.json)")
    return 0
