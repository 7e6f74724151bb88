"""proxqp's iteration limit on the library's own QPs: does ``max_iter`` change an outcome.

``python analysis/proxqp_max_iter.py --scenario all --out docs/data/proxqp_max_iter.json``
records the QPs of closed-loop runs of ``proposed_hqp_qp`` (as ``uvms-opt bench
solvers`` does: every HQP level QP and every allocation QP,
:func:`uvms_opt.bench.problems.record`) and solves each with proxqp, cold and
warm, once with each setting of ``--settings`` (the library's tolerances,
``eps_abs = 1e-9``, ``eps_rel = 0``, with proxsuite's default 10 000
iterations and with the bounds given). Per setting it reports the benchmark's
summary row (success, failures, errors, times: :func:`uvms_opt.bench.solvers.summarize`)
and, per problem against the first setting, how many outcomes differ: found,
success, and the largest change of ``‖x − x_ref‖_∞`` (the distance to the
benchmark's reference point). ``--every K`` keeps every K-th
problem (a reduced set). docs/reliability.md, "Solvers".
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

from uvms_opt.bench import solvers as bench
from uvms_opt.bench.problems import record
from uvms_opt.qp.solve import _OPTIONS
from uvms_opt.sim import load

BASE = {"eps_abs": 1e-9, "eps_rel": 0.0}
"""The library's proxqp tolerances before the iteration limit (docs/benchmarks.md)."""


def _solve_all(records: list[Any], options: dict[str, Any]) -> tuple[list[Any], float]:
    """The benchmark's proxqp rows (cold, warm) with ``options``; and the wall time [s]."""
    saved = dict(_OPTIONS["proxqp"])
    _OPTIONS["proxqp"].clear()
    _OPTIONS["proxqp"].update(options)  # the dict the benchmark reads
    t0 = time.perf_counter()
    try:
        outcomes, _ = bench.solve_set(records, ["proxqp"], warm=True, cvxpy=False, native=False)
    finally:
        _OPTIONS["proxqp"].clear()
        _OPTIONS["proxqp"].update(saved)
    return outcomes, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; write ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="all", help="line, circle, tight, fault or all")
    ap.add_argument("--every", type=int, default=1, help="keep every K-th problem")
    ap.add_argument("--settings", default="10000,1000",
                    help="max_iter values, comma-separated (the first is the baseline)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    names = ["line", "circle", "tight", "fault"] if args.scenario == "all" else [args.scenario]
    records = []
    for name in names:
        t0 = time.perf_counter()
        got = record(load(name))
        for r in got:
            r.name = f"{name}-{r.name}"
        records.extend(got[:: args.every])
        print(f"recorded {name}: {len(got)} QPs ({time.perf_counter() - t0:.0f} s)", flush=True)
    rows: dict[str, Any] = {}
    first: dict[tuple[str, str], Any] | None = None
    for max_iter in (int(s) for s in args.settings.split(",")):
        options = {**BASE, "max_iter": max_iter}
        outcomes, wall = _solve_all(records, options)
        by = {(o.backend, o.problem): o for o in outcomes}
        summaries = {s.backend: s.as_dict() for s in bench.summarize(outcomes)}
        for s in summaries.values():
            s.pop("messages", None)
        row: dict[str, Any] = {"options": options, "wall_s": round(wall, 2),
                               "summary": summaries}  # fmt: skip
        if first is not None:
            diff = {"found": 0, "success": 0, "max_error_change": 0.0}
            for key, o in by.items():
                a = first[key]
                diff["found"] += a.found != o.found
                diff["success"] += a.success != o.success
                if a.found and o.found and not (math.isnan(a.error) or math.isnan(o.error)):
                    diff["max_error_change"] = max(diff["max_error_change"], abs(a.error - o.error))
            row["differs_from_first"] = diff
        else:
            first = by
        rows[f"max_iter={max_iter}"] = row
        print(json.dumps({f"max_iter={max_iter}": row}, indent=1), flush=True)
    report = {"command": "python analysis/proxqp_max_iter.py " + " ".join(sys.argv[1:]),
              "problems": len(records), "scenarios": names, "every": args.every,
              "rows": rows}  # fmt: skip
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
