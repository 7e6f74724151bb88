"""``uvms-opt campaign``: methods on the same seeded draws of the conditions; table and summary."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from .common import HelpFormatter

__all__ = ["MAX_RUNS", "add_parser", "check_campaign_folder", "run"]

MAX_RUNS = 10_000
"""Most draws of one campaign command. The draws are made up front, 2.1 ms and 3 KB each
on this machine (``draws(2000, ...)``: 4.3 s, 3.0 KB a draw, loaded), so ``--runs 1e12``
used to sit for hours before its first run; 10 000 is 50 times the documented 200-run
campaigns, and about 3 h of runs per method at 1 s each on one core."""


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "campaign",
        help="run methods on many seeded draws of the conditions (docs/robustness.md)",
        description="Run every method on the same draws of the conditions (model error per\n"
        "parameter group, current, payload, sensor offsets, noise seed, a fault) and write\n"
        "DIR/runs/ (one file per run: the same command again skips them), DIR/table.parquet,\n"
        "DIR/summary.json, DIR/summary.md and DIR/figures/.",
        epilog="distributions: a number, const(x), uniform(a,b), normal(mean,sigma),\n"
        "choice(a,b,...), none; names: uncertainty_level, uncertainty_sign, current_scale,\n"
        "current_phase_deg, current_heading_deg, payload_mass, offset_scale, offset_sign,\n"
        "fault, fault_at (docs/robustness.md).\n\n"
        "exit status: 0 done, no run failed; 1 done, some runs failed or diverged;\n"
        "2 bad input or an output folder that cannot be used; 130 interrupted.",
        formatter_class=HelpFormatter,
    )
    p.add_argument("--scenario", default="line", help="line, circle, tight, fault or a TOML path")
    p.add_argument(
        "--methods",
        required=True,
        help="comma-separated labels <method>[@<tag>], e.g. proposed_c1,idc_c1",
    )
    p.add_argument("--settings", default=None, metavar="FILE",
                   help="JSON or TOML: method label -> its own changes of the controller, "
                   "estimator, planner tables (docs/robustness.md)")  # fmt: skip
    p.add_argument("--runs", type=int, required=True, help=f"number of draws N (1..{MAX_RUNS})")
    p.add_argument("--seed", type=int, default=0, help="the campaign's seed K")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=DIST,...",
                   help="distributions replacing the defaults")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    p.add_argument("--scheduler", default=None,
                   help="a dask.distributed address, or local:W for a LocalCluster")  # fmt: skip
    p.add_argument("--out", required=True, metavar="DIR", help="the campaign folder")
    p.set_defaults(run=run)


def check_campaign_folder(value: str) -> Path:
    """``--out``: missing (its parent writable), empty, or a campaign folder; else ConfigError."""
    from ..exceptions import ConfigError
    from ..outputs import check_placement

    out = Path(value)
    if out.exists() and not out.is_dir():
        raise ConfigError("out", f"{out} is a file, not a folder")
    absolute = Path(os.path.abspath(out))
    try:
        real = absolute.resolve()
    except (OSError, RuntimeError):
        raise ConfigError("out", f"{value!r} cannot be resolved (a symbolic-link loop?)") from None
    # not in another run's set, a staging folder or the package
    check_placement(absolute, real, value)
    if out.is_dir():
        names = [n for n in os.listdir(out) if not n.startswith(".")]
        if names and "campaign.json" not in names:
            raise ConfigError("out", f"{out} holds files and no campaign.json: use another folder")
        if not os.access(out, os.W_OK):
            raise ConfigError("out", f"{out} cannot be written")
        return out
    parent = out.parent if str(out.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not os.access(parent, os.W_OK):
        raise ConfigError("out", f"{out} cannot be created ({parent} is not writable)")
    return out


def run(args: argparse.Namespace) -> int:
    """Run the campaign into ``--out``; 1 when a run failed or diverged."""
    out = check_campaign_folder(args.out)  # before anything is computed
    if not 1 <= args.runs <= MAX_RUNS:
        from ..exceptions import ParameterError

        raise ParameterError("runs", f"expected an integer in [1, {MAX_RUNS}], got {args.runs}")
    from ..campaign import executor_for, parse_vary, run_campaign
    from ..campaign.settings import load_settings, method_of, validate_settings
    from ..exceptions import ParameterError
    from ..sim import load
    from ..sim.compare import parse_method

    vary = parse_vary(",".join(args.vary)) if args.vary else {}
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        parse_method(method_of(m))
    settings = validate_settings(load_settings(args.settings), methods) if args.settings else {}
    if args.workers is not None and args.workers < 1:
        raise ParameterError("workers", f"expected an integer >= 1, got {args.workers}")
    scenario = load(args.scenario)
    ex = executor_for(args.workers, args.scheduler)
    try:
        res = run_campaign(scenario, methods, args.runs, ex, out, progress=True,
                           seed=args.seed, vary=vary, settings=settings)  # fmt: skip
    finally:
        ex.close()
    print(
        f"{len(res.rows)} runs ({res.n_run} run now, {res.n_skipped} found done), "
        f"{res.n_failed} failed; wrote {out.resolve()}/table.parquet, summary.json, summary.md, "
        "figures/"
    )
    return 1 if res.n_failed else 0
