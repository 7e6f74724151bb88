"""Whether the working tree's runs are a former version's, every array bit for bit.

Run: ``python benchmarks/same_runs.py --before REV [--scenarios line,circle,tight,fault]
[--methods M1,M2,...] [--workdir DIR]``. The package at git revision REV and the
working tree are imported side by side (as in ``bench_ab.py``); each runs
``simulate()`` of every method (default: the ``compare`` methods) on every
scenario, and every array of the two results (all but the wall and compute
times) and their status and message are compared exactly. Prints one line per
run and exits 1 if any differs: the check behind "the same numbers" in
docs/benchmarks.md for a change meant only to be faster.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.sim.compare import PAPER_METHODS, parse_method

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_ab import version

UNTIMED = ("wall_time", "compute_time")


def differences(a: Any, b: Any) -> list[str]:
    """The names of the fields where two SimulationResults differ (NaN equals NaN)."""
    out = []
    for name, va in vars(a).items():
        if name in UNTIMED:
            continue
        vb = getattr(b, name)
        if isinstance(va, np.ndarray):
            nan_ok = va.dtype.kind in "fc"
            if va.shape != vb.shape or not np.array_equal(va, vb, equal_nan=nan_ok):
                out.append(name)
        elif name in ("status", "message") and va != vb:
            out.append(name)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="git revision to compare with")
    parser.add_argument("--scenarios", default="line,circle,tight,fault")
    parser.add_argument("--methods", default=",".join(PAPER_METHODS))
    parser.add_argument("--workdir", type=Path, default=None,
                        help="keeps the copies and their kernels between runs")  # fmt: skip
    args = parser.parse_args()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="same_runs_"))
    a = version(args.before, "uvms_opt_same_a", workdir)
    b = version(None, "uvms_opt_same_b", workdir)
    old = importlib.import_module(f"{a.__name__}.sim")
    new = importlib.import_module(f"{b.__name__}.sim")
    differ = 0
    for scenario in args.scenarios.split(","):
        for method in args.methods.split(","):
            controller, planner, allocator = parse_method(method)
            ra = old.simulate(old.load(scenario), planner, controller, allocator)
            rb = new.simulate(new.load(scenario), planner, controller, allocator)
            diff = differences(ra, rb)
            differ += bool(diff)
            verdict = "same" if not diff else "DIFFERENT: " + ", ".join(diff)
            print(f"{scenario:7s} {method:16s} {rb.status:9s} {verdict}", flush=True)
    print(f"{differ} of the runs differ from {args.before}'s")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
