"""One hierarchical-QP planning step (docs/model.md §13), building included, and its parts.

Run: ``python benchmarks/bench_hqp.py [--save]`` (one core; ``--save`` writes
``benchmarks/results/hqp.json`` and ``.md``). Target (issue 6): a strict-hierarchy
planning step ≤ 100 µs median. A step is what ``KinematicPlanner.run`` does per
period: FK + J, the task targets, M* and n* for the actuator rows, the stack,
every level's QP built and solved, the typed result, RK4 of ξ_d — on the states
of the plan, ζ_prev the previous planned velocity. The parts are timed on the
very problems the planner builds. Each row is the median of three repeats
(medians of single calls); the closed-form c1 step is timed alongside as the
machine's yardstick (docs/model.md §8: 32–34 µs on a quiet machine).
"""

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import uvms_opt
from uvms_opt.bench import Timing, pin_to_one_core, save_results, time_callable
from uvms_opt.planning import Configuration, PlannerConfig, build_planner, load_scenario
from uvms_opt.planning.hqp import HQPSettings, build_hqp_planner, build_level, solve_stack
from uvms_opt.planning.planner import integrate_configuration
from uvms_opt.qp import solve
from uvms_opt.qp.daqp_native import solve_daqp

TARGET_US = 100.0
REPEATS = 3


def cycle(items: Sequence[Any]) -> Callable[[], Any]:
    """The items one after the other, round and round."""
    state = {"i": -1}

    def nxt() -> Any:
        state["i"] = (state["i"] + 1) % len(items)
        return items[state["i"]]

    return nxt


def step_of(planner, states, model):
    """One planning period: FK + J, the resolution, RK4 of ξ_d."""

    def step():
        xi, t, zp = states()
        zeta = planner.velocity(Configuration.of(model, xi), t, zp)
        return integrate_configuration(xi, zeta, planner.dt)

    return step


def timed(name: str, fn: Callable[[], object], calls: int) -> Timing:
    """Median of REPEATS medians (and their p99, min) of ``calls`` single calls."""
    runs = [time_callable(name, fn, calls=calls) for _ in range(REPEATS)]
    mid = sorted(runs, key=lambda r: r.median_us)[REPEATS // 2]
    print(f"{name:50s} median {mid.median_us:7.1f} us  p99 {mid.p99_us:7.1f} us  "
          f"(repeats {', '.join(f'{r.median_us:.1f}' for r in runs)})", flush=True)  # fmt: skip
    return mid


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/hqp.*")
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    pinned = pin_to_one_core()
    model = uvms_opt.load_model()
    rows: list[Timing] = []
    strict_steps: list[Timing] = []
    yardstick: dict[str, float] = {}
    backend_us: dict[str, float] = {}
    shortcut_share: dict[str, float] = {}

    for scenario in ("line", "circle"):
        cfg = PlannerConfig.from_scenario(load_scenario(scenario), variant="c1")
        strict = build_hqp_planner(model, cfg)
        plan = strict.run()  # realistic states: along the HQP plan itself
        if not plan.ok:
            raise SystemExit(f"{scenario}: the HQP plan failed: {plan.message}")
        backend_us[scenario] = float(np.median(plan.solve_time) * 1e6)
        states = [(plan.xi[i], plan.time[i], plan.zeta[i - 1]) for i in range(1, len(plan.time))]
        planners = {
            "strict (default: daqp native, shortcut)": strict,
            "strict, no shortcut (daqp native)": build_hqp_planner(
                model, cfg, HQPSettings(shortcut=False)
            ),
            "strict, no shortcut, daqp via qpsolvers": build_hqp_planner(
                model, cfg, HQPSettings(shortcut=False, native=False)
            ),
            "weighted (one QP)": build_hqp_planner(model, cfg, HQPSettings(mode="weighted")),
            "closed form c1 (yardstick)": build_planner(model, cfg),
        }
        for label, planner in planners.items():
            t = timed(f"{scenario} step {label}", step_of(planner, cycle(states), model),
                      args.calls)  # fmt: skip
            rows.append(t)
            if label.startswith("strict (default"):
                strict_steps.append(t)
            if label.startswith("closed form"):
                yardstick[scenario] = t.median_us

        # The parts, on the very problems the planner builds along the plan.
        confs = [(Configuration.of(model, xi), t, zp) for xi, t, zp in states[::5]]
        pick = cycle(confs)
        rows.append(timed(f"{scenario} build_stack (targets, M*, n*, rows)",
                          lambda p=pick, s=strict: s.build_stack(*p()), args.calls))  # fmt: skip
        stacks = [strict.build_stack(*c) for c in confs]
        results = [solve_stack(st, strict.settings) for st in stacks]
        shortcut_share[scenario] = float(np.mean([r.solve_time == 0.0 for r in results]))
        next_stack = cycle(stacks)
        rows.append(timed(f"{scenario} solve_stack (levels built and solved, result)",
                          lambda p=next_stack, s=strict: solve_stack(p(), s.settings),
                          args.calls))  # fmt: skip
        rows.append(timed(f"{scenario} build_level(0)",
                          lambda p=next_stack: build_level(p(), 0), args.calls))  # fmt: skip
        next_first = cycle([build_level(st, 0) for st in stacks])
        rows.append(timed(f"{scenario} level-0 QP solve: daqp native",
                          lambda p=next_first: solve_daqp(p()), args.calls))  # fmt: skip
        rows.append(timed(f"{scenario} level-0 QP solve: daqp via qpsolvers",
                          lambda p=next_first: solve(p(), "daqp"), args.calls))  # fmt: skip

    worst = max(t.median_us for t in strict_steps)
    ratio = max(s.median_us / yardstick[sc] for s, sc in zip(strict_steps, ("line", "circle"),
                                                              strict=True))  # fmt: skip
    met = worst <= TARGET_US
    extra_rows = [
        f"| {sc}: backend time per strict step along the plan (0 where the shortcut "
        f"answered) | {us:.2f} | | |"
        for sc, us in backend_us.items()
    ]
    line = (f"Target ≤ {TARGET_US:.0f} µs median for a strict step: "
            f"{'met' if met else 'MISSED'} (slowest {worst:.1f} µs, "
            f"{ratio:.2f}× the closed-form c1 step timed alongside).")  # fmt: skip
    print(line)
    if args.save:
        save_results(
            Path(__file__).parent / "results", "hqp",
            "Hierarchical QP planning step (FK + J, targets, M*, n*, stack, level QPs built "
            "and solved, result, RK4 of xi_d over 20 ms)",
            "python benchmarks/bench_hqp.py --save", rows, pinned=pinned,
            target={"strict_step_median_us": TARGET_US, "met": met,
                    "ratio_to_closed_form_c1": ratio},
            target_line=line, extra_rows=extra_rows,
            extra={"backend_time_per_step_us": backend_us,
                   "shortcut_share_of_steps": shortcut_share, "repeats": REPEATS},
        )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
