"""Whole closed-loop runs timed against a former version of the package, paired in one process.

Run: ``python benchmarks/bench_runs_ab.py [--before REV] [--after REV] [--save]``.
The package at the two git revisions (``--before`` default d942264, the code
before issue 16; ``--after`` default the working tree) is imported as
``uvms_opt_runs_before`` and ``uvms_opt_runs_after`` (its imports are
relative). For each scenario and method, each version runs ``simulate()``
once untimed (its numba kernels' compilation or cache load and the method's
warm-up), then ``--repeats`` pairs alternately — A then B, B then A — each
timed as the wall time of the whole ``simulate()`` call (the assembly with
its offline plan, the loop, the record). Reported per method: the median wall
time of each version, in µs per control period, and the median of the paired
speed-ups (before / after of each pair), which a shared, noisy machine spoils
far less than two benchmark runs one after the other. The two versions'
metrics are compared too (``same`` in the table: every metric but the
timings equal). ``--save`` writes ``benchmarks/results/runs_ab.{json,md}`` (with ``--cold-plans``:
``runs_ab_cold.*``). The after-version keeps its recent offline plans
(``uvms_opt.sim.components.cached_plan``) and its online HQP's δ̂-free
solutions (``FREE_SOLUTIONS``): its timed runs reuse those of the untimed
one, as the draws of a campaign do; ``--cold-plans`` clears both
before each of its runs, so that every run plans again as a first run does.
The first run compiles each copy's kernels (about a minute each);
``--workdir`` keeps them for the next run.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.bench import pin_to_one_core

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_ab import version

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("proposed_c1", "hinf_ekf_c1", "proposed_c2", "idc_c1", "proposed_hqp_qp")
TIMINGS = ("compute_us_median", "compute_us_max", "wall_s")


def same_metrics(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Every metric but the timings equal (NaN equal to NaN)."""
    for key, value in a.items():
        if key in TIMINGS:
            continue
        other = b.get(key)
        if isinstance(value, float) and isinstance(other, float):
            if not (value == other or (math.isnan(value) and math.isnan(other))):
                return False
        elif value != other:
            return False
    return True


def time_pair(run_a: Any, run_b: Any, repeats: int) -> tuple[list[float], list[float]]:
    """Wall times [s] of ``run_a`` and ``run_b``, ``repeats`` pairs in alternating order."""
    pc = time.perf_counter
    ta: list[float] = []
    tb: list[float] = []
    for i in range(repeats):
        first, second = (run_a, run_b) if i % 2 == 0 else (run_b, run_a)
        t0 = pc()
        first()
        t1 = pc()
        second()
        t2 = pc()
        if i % 2 == 0:
            ta.append(t1 - t0)
            tb.append(t2 - t1)
        else:
            tb.append(t1 - t0)
            ta.append(t2 - t1)
    return ta, tb


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="d942264", help="git revision A (default d942264)")
    parser.add_argument("--after", default=None, help="git revision B (default: working tree)")
    parser.add_argument("--repeats", type=int, default=6, help="timed pairs per method")
    parser.add_argument("--scenarios", default="line,circle")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--workdir", type=Path, default=None)
    parser.add_argument("--cold-plans", action="store_true",
                        help="clear the after-version's kept closed-form plans before each of "
                             "its runs (each plans again, as the first run of a scenario does)")
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/runs_ab.*")
    args = parser.parse_args()
    pin_to_one_core()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_runs_ab_"))
    old = version(args.before, "uvms_opt_runs_before", workdir)
    new = version(args.after, "uvms_opt_runs_after", workdir)
    sim_a, sim_b = importlib.import_module(f"{old.__name__}.sim"), importlib.import_module(
        f"{new.__name__}.sim"
    )
    from uvms_opt.sim.compare import parse_method

    # the after-version's kept offline plans and online HQP solutions (None where it has none)
    components = importlib.import_module(f"{new.__name__}.sim.components")
    plans = getattr(components, "_PLANS", None)
    free = getattr(components, "FREE_SOLUTIONS", None)

    after = args.after or "the working tree"
    print(f"before {args.before}, after {after} ({workdir})", flush=True)
    rows: list[dict[str, Any]] = []
    for scenario in args.scenarios.split(","):
        sc_a, sc_b = sim_a.load(scenario), sim_b.load(scenario)
        for method in args.methods.split(","):
            controller, planner, allocator = parse_method(method)

            def run_a(s: Any = sc_a, p: str = planner, c: str = controller,
                      a: str = allocator) -> Any:  # fmt: skip
                return sim_a.simulate(s, p, c, a)

            def run_b(s: Any = sc_b, p: str = planner, c: str = controller,
                      a: str = allocator) -> Any:  # fmt: skip
                if args.cold_plans:  # plan again, as a run on a new scenario does
                    for kept in (plans, free):
                        if kept is not None:
                            kept.clear()
                return sim_b.simulate(s, p, c, a)

            res_a, res_b = run_a(), run_b()  # untimed: compilation, warm-up
            n = int(res_b.time.shape[0])
            ta, tb = time_pair(run_a, run_b, args.repeats)
            ratio = [a / b for a, b in zip(ta, tb, strict=True)]
            row = {
                "scenario": scenario, "method": method, "periods": n,
                "before_us_per_period": float(np.median(ta)) / n * 1e6,
                "after_us_per_period": float(np.median(tb)) / n * 1e6,
                "speedup_median": float(np.median(ratio)),
                "speedup_min": float(np.min(ratio)), "speedup_max": float(np.max(ratio)),
                "same_metrics": same_metrics(sim_a.metrics(res_a), sim_b.metrics(res_b)),
                "before_wall_s": ta, "after_wall_s": tb,
            }  # fmt: skip
            rows.append(row)
            print(f"{scenario:7s} {method:16s} before {row['before_us_per_period']:7.1f} "
                  f"after {row['after_us_per_period']:7.1f} us/period  speed-up "
                  f"{row['speedup_median']:.2f}x ({row['speedup_min']:.2f}-"
                  f"{row['speedup_max']:.2f})  same metrics {row['same_metrics']}",
                  flush=True)  # fmt: skip
    if args.save:
        _save(rows, args, after)
    return 0


def _save(rows: list[dict[str, Any]], args: argparse.Namespace, after: str) -> None:
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/bench_runs_ab.py " + " ".join(sys.argv[1:])
    meta = {
        "command": command.strip(), "before": args.before, "after": after,
        "repeats": args.repeats, "cold_plans": args.cold_plans,
        "python": platform.python_version(),
        "machine": platform.processor() or platform.machine(), "numpy": np.__version__,
    }  # fmt: skip
    stem = "runs_ab_cold" if args.cold_plans else "runs_ab"
    (out / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    lines = [
        f"Whole runs, `{meta['command']}` (before {args.before}, after {after}, "
        f"{args.repeats} paired runs per method, one core; "
        + ("each after-run plans again" if args.cold_plans
           else "the after-version's offline plans and online HQP solutions kept from the "
           "untimed run")
        + ").",
        "",
        "| scenario | method | before µs/period | after µs/period | speed-up (median of pairs) "
        "| range | same metrics |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['method']} | {r['before_us_per_period']:.1f} | "
            f"{r['after_us_per_period']:.1f} | {r['speedup_median']:.2f}× | "
            f"{r['speedup_min']:.2f}–{r['speedup_max']:.2f} | "
            f"{'yes' if r['same_metrics'] else 'no'} |"
        )
    (out / f"{stem}.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
