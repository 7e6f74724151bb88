"""The whole closed loop: one run of a method on a scenario, against real time.

Run: ``python benchmarks/bench_loop.py [--save]`` (pins itself to one core; with
``--save`` writes ``benchmarks/results/loop.json`` and ``.md``). Target (issue 5):
one closed-loop run of proposed_c1 at least 50× faster than real time. Each run
is timed whole (planning, estimation, control, allocation, the plant, logging);
the per-period compute time (estimator + controller + allocator) is the
harness's own record. The first run (numba cache load) is not counted.

The machine is shared with other sessions, whose load only ever adds time: each
run is repeated five times and the target is judged on the fastest run (as
``timeit`` does), with the median reported beside it.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from uvms_opt.bench import machine_info, pin_to_one_core, save_results
from uvms_opt.bench.timing import Timing
from uvms_opt.sim import load, metrics, simulate

TARGET_RATIO = 50.0
RUNS = 5
METHODS = (("proposed", "c1"), ("hinf_ekf", "c1"), ("proposed", "c2"), ("proposed", "hqp"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/loop.*")
    args = parser.parse_args()
    pinned = pin_to_one_core()
    machine = machine_info()
    print(f"Machine: {machine['cpu']}, pinned to one core: {pinned}", flush=True)
    timings, rows, ratios = [], [], {}
    for scenario in ("line", "circle"):
        sc = load(scenario)
        for controller, planner in METHODS:
            simulate(sc, planner, controller)  # warm-up: numba cache, imports
            walls = []
            for _ in range(RUNS):
                t0 = time.perf_counter()
                r = simulate(sc, planner, controller)
                walls.append(time.perf_counter() - t0)
            m = metrics(r)
            wall = float(np.min(walls))
            ratio = m["sim_s"] / wall
            median_ratio = m["sim_s"] / float(np.median(walls))
            name = f"{scenario} {controller}_{planner}"
            ratios[name] = ratio
            ratios[f"{name} (median run)"] = median_ratio
            samples = np.array(walls) * 1e6 / len(r.time)  # µs per control period
            timings.append(
                Timing(
                    name=f"{name}: one control period (whole run / N)",
                    median_us=float(np.median(samples)), p99_us=float(samples.max()),
                    min_us=float(samples.min()), calls=len(walls),
                )
            )  # fmt: skip
            rows.append(
                f"| {name} | {m['sim_s']:.0f} | {wall:.3f} | {ratio:.1f}× | {median_ratio:.1f}× | "
                f"{m['compute_us_median']:.0f} |"
            )
            print(
                f"{name:26s} {m['sim_s']:5.0f} s simulated in {wall:6.3f} s wall (fastest of "
                f"{RUNS}): {ratio:6.1f}× real time (median run {median_ratio:.1f}×); compute "
                f"{m['compute_us_median']:.0f} µs median per period",
                flush=True,
            )
    key = "line proposed_c1"
    met = ratios[key] >= TARGET_RATIO
    line = (
        f"Target: proposed_c1 ≥ {TARGET_RATIO:.0f}× real time — "
        f"{'met' if met else 'MISSED'} ({ratios[key]:.1f}× on the line, "
        f"{ratios['circle proposed_c1']:.1f}× on the circle; fastest of {RUNS} runs)."
    )
    print(line, flush=True)
    if args.save:
        header = [
            "", "| run | simulated [s] | fastest wall [s] | × real time | median run | "
            "compute per period [µs] |",
            "|---|---|---|---|---|---|", *rows,
        ]  # fmt: skip
        save_results(
            Path(__file__).parent / "results", "loop", "Closed-loop runs against real time",
            "python benchmarks/bench_loop.py --save", timings, pinned=pinned,
            target={"ratio": TARGET_RATIO, "met": met, "ratios": ratios},
            target_line=line, extra_rows=header,
        )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
