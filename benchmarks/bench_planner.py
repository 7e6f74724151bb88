"""One closed-form planning step per variant (FK + J, task targets, resolution, integration).

Run: ``python benchmarks/bench_planner.py`` (one core; writes
``benchmarks/results/planner.json`` and ``.md``). Target (issue 3): ≤ 50 µs median.
"""

import json
import sys
from pathlib import Path

import uvms_opt
from uvms_opt.bench import machine_info, pin_to_one_core, time_callable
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
    result = {
        "command": "python benchmarks/bench_planner.py",
        "machine": machine_info(),
        "pinned_to_one_core": pinned,
        "timings": [t.as_dict() for t in rows],
        "target": {"plan_step_median_us": TARGET_US, "met": worst <= TARGET_US},
    }
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "planner.json").write_text(json.dumps(result, indent=2))
    lines = [
        "# Closed-form planning step",
        "",
        f"Command: `{result['command']}`  ",
        f"Machine: {result['machine']['cpu']}, {result['machine']['cores']} cores, pinned to "
        f"one: {pinned}",
        "",
        "One step = forward kinematics + J, task targets, resolution, "
        "RK4 integration of ξ_d over 20 ms.",
        "",
        "| scenario, variant | median µs | p99 µs |",
        "|---|---|---|",
    ]
    lines += [f"| {t.name} | {t.median_us:.1f} | {t.p99_us:.1f} |" for t in rows]
    lines += [
        "",
        f"Target ≤ {TARGET_US:.0f} µs median: {'met' if worst <= TARGET_US else 'MISSED'} "
        f"(slowest {worst:.1f} µs).",
    ]
    (out / "planner.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
