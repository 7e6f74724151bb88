"""The receding-horizon planner ``rhc`` (docs/receding.md): time per update against its budget.

Run: ``python benchmarks/bench_rhc.py [--save]`` (one core; ``--save`` writes
``benchmarks/results/rhc.json`` and ``.md``). On the shipped 30 s line with the
default ``[planner.rhc]`` (and ``[planner.trajopt]``):

1. Offline (δ̂ = 0, :meth:`~uvms_opt.planning.trajopt.RecedingHorizon.offline_plan`):
   the first window's time (before the run, not budgeted) and every later
   update's — median, 90th percentile, worst — against the budget K Δt (the
   update period, K control periods of Δt); the updates' SQP statuses,
   iterations and the periods' statuses.
2. The closed loop ``proposed_rhc`` (the proposed controller's δ̂): the same
   numbers of its updates, the run's status and wall time, and its energy and
   IAE_pos beside ``proposed_trajopt`` and ``proposed_c2`` on the same scenario.
3. The budget's trade-off: the closed loop again with ``max_iterations`` 3 and
   10 and with ``period`` 50 (the rest the defaults); the first ten rejected
   updates of each are kept in the record (``rejected``).
"""

import argparse
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.bench import pin_to_one_core, save_record
from uvms_opt.bench.timing import machine_info
from uvms_opt.planning.trajopt import RecedingSettings, TrajoptSettings, build_receding_horizon
from uvms_opt.sim import build_method, load, metrics, nominal_model

COMMAND = "python benchmarks/bench_rhc.py --save"
SCENARIO = "line"


def _update_times(updates: list[Any] | tuple[Any, ...], budget: float) -> dict[str, Any]:
    """The later updates' times against ``budget`` [s], and their statuses."""
    later = list(updates[1:])
    times = np.array([u.solve_time for u in later])
    counts: dict[str, int] = {}
    sqp: dict[str, int] = {}
    for u in later:
        counts[u.status] = counts.get(u.status, 0) + 1
        sqp[u.sqp_status] = sqp.get(u.sqp_status, 0) + 1
    first = updates[0]
    return {
        "budget_s": budget,
        "first_window_s": first.solve_time,
        "first_window_status": first.status,
        "first_window_sqp_status": first.sqp_status,
        "first_window_iterations": first.iterations,
        "n_updates": len(later),
        "n_accepted": sum(u.accepted for u in later),
        "statuses": dict(sorted(counts.items())),
        "sqp_statuses": dict(sorted(sqp.items())),
        "iterations_median": float(np.median([u.iterations for u in later])),
        "update_median_s": float(np.median(times)),
        "update_p90_s": float(np.percentile(times, 90)),
        "update_max_s": float(times.max()),
        "n_over_budget": int(np.count_nonzero(times > budget)),
        "worst_at_t_s": float(later[int(np.argmax(times))].time),
        "per_update": [u.as_dict() for u in updates],
    }


def _print(label: str, r: dict[str, Any]) -> None:
    print(f"{label}: first window {r['first_window_s']:.2f} s ({r['first_window_sqp_status']}, "
          f"{r['first_window_iterations']} it); {r['n_updates']} updates, {r['n_accepted']} "
          f"accepted {r['statuses']}; per update median {r['update_median_s']:.3f} s, p90 "
          f"{r['update_p90_s']:.3f} s, worst {r['update_max_s']:.3f} s (budget "
          f"{r['budget_s']:.3f} s, {r['n_over_budget']} over)", flush=True)  # fmt: skip


def offline() -> dict[str, Any]:
    """Part 1 (module docstring)."""
    scenario = load(SCENARIO)
    model = nominal_model(scenario)
    xi0 = model.initial_state()[0]
    tables = scenario.table["planner"]
    settings = RecedingSettings.from_table(tables.get("rhc"))
    rh = build_receding_horizon(model, scenario.planner,
                                TrajoptSettings.from_table(tables.get("trajopt")), settings, xi0,
                                scenario.duration)  # fmt: skip
    t0 = time.perf_counter()
    plan = rh.offline_plan()
    elapsed = time.perf_counter() - t0
    row = _update_times(plan.updates, settings.period * scenario.dt)
    row.update(
        {
            "settings": settings.to_record(),
            "plan_status": plan.status,
            "plan_message": plan.message,
            "wall_s": elapsed,
            "max_error_position_mm": 1e3 * float(plan.error_position.max()),
            "max_error_orientation_deg": float(np.degrees(plan.error_orientation.max())),
        }
    )
    _print("offline", row)
    return row


def closed_loop() -> dict[str, Any]:
    """Part 2 (module docstring)."""
    scenario = load(SCENARIO)
    method = build_method(scenario, "rhc")
    t0 = time.perf_counter()
    result = method.run()
    elapsed = time.perf_counter() - t0
    settings = RecedingSettings.from_table(scenario.table["planner"].get("rhc"))
    row = _update_times(method.source.updates, settings.period * scenario.dt)
    m = metrics(result)
    row.update({"status": result.status, "message": result.message, "run_wall_s": elapsed,
                "build_s": method.build_time, "energy": m["energy"], "iae_pos": m["iae_pos"],
                "compute_max_s": float(np.max(result.compute_time))})  # fmt: skip
    _print("closed loop", row)
    print(f"  run {result.status} in {elapsed:.1f} s; energy {m['energy']:.0f}, IAE_pos "
          f"{m['iae_pos']:.4f}", flush=True)  # fmt: skip
    others = {}
    for planner in ("trajopt", "c2"):
        r = build_method(scenario, planner).run()
        mm = metrics(r)
        others[f"proposed_{planner}"] = {"status": r.status, "energy": mm["energy"],
                                         "iae_pos": mm["iae_pos"]}  # fmt: skip
        print(f"  proposed_{planner}: {r.status}, energy {mm['energy']:.0f}, IAE_pos "
              f"{mm['iae_pos']:.4f}", flush=True)  # fmt: skip
    row["others"] = others
    return row


SWEEP = ({"max_iterations": 3}, {"max_iterations": 10}, {"period": 50})


def sweep() -> list[dict[str, Any]]:
    """Part 3 (module docstring)."""
    rows = []
    for changes in SWEEP:
        scenario = load(SCENARIO, {"planner": {"rhc": changes}})
        method = build_method(scenario, "rhc")
        t0 = time.perf_counter()
        result = method.run()
        elapsed = time.perf_counter() - t0
        settings = RecedingSettings.from_table(scenario.table["planner"]["rhc"])
        row = _update_times(method.source.updates, settings.period * scenario.dt)
        row["rejected"] = [u for u in row.pop("per_update") if not u["accepted"]][:10]
        m = metrics(result)
        row.update(
            {
                "changes": changes,
                "status": result.status,
                "message": result.message,
                "run_wall_s": elapsed,
                "energy": m["energy"],
                "iae_pos": m["iae_pos"],
            }
        )
        _print(f"closed loop {changes}", row)
        print(f"  run {result.status}; energy {m['energy']:.0f}, IAE_pos {m['iae_pos']:.4f}",
              flush=True)  # fmt: skip
        rows.append(row)
    return rows


def markdown(record: dict[str, Any]) -> str:
    """The results as a page."""
    m = record["machine"]
    lines = [
        "# Receding horizon (planner rhc): time per update against its budget",
        "",
        f"Command: `{record['command']}` at revision {record['revision']}  ",
        f"Machine: {m['cpu']}, {m['cores']} cores, pinned to one: {record['pinned']}, "
        f"Python {m['python']}; load average at the start {record['load_average']}  ",
        f"Scenario: the shipped `{SCENARIO}` (30 s); `[planner.rhc]` "
        f"{record['offline']['settings']}",
        "",
        "| run | first window s | updates | accepted | statuses | median it | median s | "
        "p90 s | worst s | budget K·Δt s | over budget |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, r in (("offline, δ̂ = 0", record["offline"]),
                     ("closed loop, proposed_rhc", record["closed_loop"])):  # fmt: skip
        lines.append(
            f"| {label} | {r['first_window_s']:.2f} ({r['first_window_sqp_status']}) | "
            f"{r['n_updates']} | {r['n_accepted']} | {r['statuses']} | "
            f"{r['iterations_median']:g} | {r['update_median_s']:.3f} | {r['update_p90_s']:.3f} | "
            f"{r['update_max_s']:.3f} | {r['budget_s']:.3f} | {r['n_over_budget']} |"
        )
    c = record["closed_loop"]
    lines += [
        "",
        f"Closed loop: `{c['status']}` in {c['run_wall_s']:.1f} s of wall time "
        f"(build {c['build_s']:.1f} s){': ' + c['message'] if c['message'] else ''}.",
        "",
        "| method | status | energy N²s | IAE_pos m·s |",
        "|---|---|---|---|",
        f"| proposed_rhc | {c['status']} | {c['energy']:.0f} | {c['iae_pos']:.4f} |",
    ]
    for name, o in c["others"].items():
        lines.append(f"| {name} | {o['status']} | {o['energy']:.0f} | {o['iae_pos']:.4f} |")
    lines += [
        "",
        "## The budget's trade-off (closed loop, the rest the defaults)",
        "",
        "| change | run | accepted | median it | median s | p90 s | worst s | budget s | "
        "over | energy N²s | IAE_pos m·s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in record["sweep"]:
        lines.append(
            f"| {r['changes']} | {r['status']} | {r['n_accepted']} of {r['n_updates']} | "
            f"{r['iterations_median']:g} | {r['update_median_s']:.3f} | {r['update_p90_s']:.3f} | "
            f"{r['update_max_s']:.3f} | {r['budget_s']:.3f} | {r['n_over_budget']} | "
            f"{r['energy']:.0f} | {r['iae_pos']:.4f} |"
        )
    lines.append("")
    return "\n".join(lines)


def _revision() -> str:
    """The git revision benchmarked, ``+dirty`` if the package's files differ from it."""
    root = Path(__file__).resolve().parents[1]
    try:

        def git(*args: str) -> str:
            out = subprocess.run(["git", *args], cwd=root, check=True, capture_output=True,
                                 text=True)  # fmt: skip
            return out.stdout.strip()

        rev = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--", "uvms_opt")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/rhc.*")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    pinned = pin_to_one_core()
    load_average = [round(v, 2) for v in os.getloadavg()]
    build_method(load(SCENARIO, {"duration": 1.0}), "rhc").run()  # compile, untimed
    record = {
        "command": COMMAND, "revision": _revision(), "machine": machine_info(), "pinned": pinned,
        "load_average": load_average, "offline": offline(), "closed_loop": closed_loop(),
        "sweep": sweep(),
    }  # fmt: skip
    if args.save:
        results = Path(__file__).parent / "results"
        json_path, md_path = save_record(results, "rhc", record, markdown(record))
        print(f"wrote {json_path}, {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
