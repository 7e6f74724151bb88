"""One closed-form planning step per variant (FK + J, task targets, resolution, integration).

Run: ``python benchmarks/bench_planner.py`` (one core; writes
``benchmarks/results/planner.json`` and ``.md``). Target (issue 3): ≤ 50 µs median.
"""

import sys
from pathlib import Path

import uvms_opt
from uvms_opt.bench import pin_to_one_core, save_results, time_callable
from uvms_opt.planning import Configuration, PlannerConfig, build_planner, load_scenario
from uvms_opt.planning.planner import integrate_configuration

TARGET_US = 50.0


def main() -> int:
    pinned = pin_to_one_core()
    model = uvms_opt.load_model()
    rows = []
    for scenario in ("line", "circle"):
        for variant in ("pinv", "c2", "c1"):
            planner = build_planner(
                model, PlannerConfig.from_scenario(load_scenario(scenario), variant=variant)
            )
            plan = planner.run()  # realistic states along the plan
            k = iter(range(10**9))

            def step(planner=planner, plan=plan, k=k):
                i = next(k) % (len(plan.time) - 1)
                xi, t = plan.xi[i], plan.time[i]
                zeta = planner.velocity(Configuration.of(model, xi), t, plan.zeta[i - 1])
                return integrate_configuration(xi, zeta, planner.dt)

            timing = time_callable(f"{scenario} {variant}", step, calls=5000)
            rows.append(timing)
            print(
                f"{timing.name:14s} median {timing.median_us:6.1f} us  p99 {timing.p99_us:6.1f} us",
                flush=True,
            )
    worst = max(t.median_us for t in rows)
    met = worst <= TARGET_US
    save_results(
        Path(__file__).parent / "results", "planner",
        "Closed-form planning step (FK + J, task targets, resolution, RK4 of xi_d over 20 ms)",
        "python benchmarks/bench_planner.py", rows, pinned=pinned,
        target={"plan_step_median_us": TARGET_US, "met": met},
        target_line=f"Target ≤ {TARGET_US:.0f} µs median: {'met' if met else 'MISSED'} "
        f"(slowest {worst:.1f} µs).",
    )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
