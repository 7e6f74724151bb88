"""The trajectory-optimization planner (docs/trajopt.md): QP backends and planning time.

Run: ``python benchmarks/bench_trajopt.py [--save]`` (one core; ``--save``
writes ``benchmarks/results/trajopt.json`` and ``.md``). Four parts:

1. Backends on the QP subproblems the SQP builds on the shipped 30 s line (at
   the warm start, ρ = 10³, and after 10 SQP iterations, ρ as the SQP left
   it): per backend the wall time (median of 3 solves; one if the first
   fails), its iteration count (-1: qpsolvers does not report it), the KKT
   residuals and the distance to Clarabel's step. ``piqp`` is PIQP as the SQP
   calls it (directly, two-sided rows, its multistage factorization), ``piqp
   (qpsolvers)`` the same solver through qpsolvers' one-sided form.
2. The whole SQP with each backend that solved every subproblem of part 1, on
   the 4 s line of 0.6 m (the test's): status, iterations, time, energy.
3. The shipped 30 s line planned with the default settings: status,
   iterations, planning time, wall and CPU (target ≤ 10 s on one core, 2 s
   as the aim; the machine is shared, so the CPU time is the one-core figure)
   and the predicted energy against the warm start's.
4. The shipped 30 s line with each Hessian and each warm start, up to 250
   iterations: status, iterations, wall and CPU time, objective.
5. The shipped circle with each warm start (exact Hessian, up to 80
   iterations): the same.
"""

import argparse
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers

from uvms_opt.bench import pin_to_one_core, save_record
from uvms_opt.bench.timing import machine_info
from uvms_opt.planning.trajopt import (
    TrajoptSettings,
    build_trajopt_planner,
    solve_qp,
    solve_sqp,
)
from uvms_opt.planning.trajopt.sqp import BACKEND_OPTIONS, QPOutcome, _solve_screened
from uvms_opt.sim import load, nominal_model

BACKENDS = ("clarabel", "piqp", "piqp (qpsolvers)", "proxqp", "osqp", "highs")
SHORT = {"trajectory": {"accel_time": 1.0, "cruise_time": 2.0, "decel_time": 1.0, "length": 0.6}}
TARGET_S, AIM_S = 10.0, 2.0
COMMAND = "python benchmarks/bench_trajopt.py --save"


def _planner(changes=None, settings=None, name="line"):
    scenario = load(name, changes or {})
    payload = (scenario.plant.payload_mass, scenario.plant.payload_net_weight)
    return build_trajopt_planner(nominal_model(scenario), scenario.planner, settings, payload)


def _through_qpsolvers(qp, backend: str) -> QPOutcome:
    """PIQP through qpsolvers' one-sided form ``G d ≤ h``, checked as :func:`solve_qp` checks.

    The SQP's route before it called PIQP directly.
    """
    problem = qpsolvers.Problem(qp.P, qp.q, qp.G, qp.h, qp.A, qp.b)
    t0 = time.perf_counter()
    sol = qpsolvers.solve_problem(problem, solver=backend, **BACKEND_OPTIONS[backend])
    elapsed = time.perf_counter() - t0
    if not sol.found or sol.x is None:
        n = qp.n_variables
        return QPOutcome("failed", np.zeros(n), np.zeros(qp.h.size), np.zeros(qp.b.size),
                         elapsed, -1, {})  # fmt: skip
    kkt = qp.kkt_residuals(sol.x, sol.z, sol.y)
    return QPOutcome("optimal", np.asarray(sol.x), sol.z, sol.y, elapsed,
                     int(getattr(sol.extras.get("info"), "iter", -1)), kkt)  # fmt: skip


def _solve(qp, backend: str) -> QPOutcome:
    if backend.endswith("(qpsolvers)"):
        return _through_qpsolvers(qp, backend.split()[0])
    return solve_qp(qp, backend)


def backends_on_subproblems() -> list[dict[str, Any]]:
    """Part 1 (module docstring)."""
    planner = _planner()
    problem = planner.problem()
    x0 = planner.warm_start(problem)
    p10 = _planner(settings=TrajoptSettings(max_iterations=10)).problem()
    r10 = solve_sqp(p10, x0)
    rho10 = r10.iterations[-1].proximal if r10.iterations else 1e3
    rows = []
    for label, prob, x, rho in (("at the warm start", problem, x0, 1e3),
                                ("after 10 SQP iterations", p10, r10.x, rho10)):  # fmt: skip
        _, full = prob.subproblem(x, rho)
        always = prob.always_carried()
        ref_qp, ref = _solve_screened(full, "clarabel", 1e-6, always, 0.5)
        for backend in BACKENDS:
            times, out = [], None
            for _ in range(3):
                t0 = time.perf_counter()
                out = _solve(ref_qp, backend)
                times.append(time.perf_counter() - t0)
                if out.status not in ("optimal", "inaccurate"):
                    break  # a failure is not timed again
            assert out is not None
            solved = out.status in ("optimal", "inaccurate")
            row = {
                "subproblem": label,
                "n_variables": ref_qp.n_variables,
                "n_rows": int(ref_qp.rows.sum()),
                "backend": backend,
                "status": out.status,
                "time_s": float(np.median(times)),
                "iterations": out.iterations,
                "kkt": out.kkt,
                "distance_to_clarabel": float(np.abs(out.d - ref.d).max()) if solved else None,
            }
            rows.append(row)
            print(f"{label:24s} {backend:16s} {out.status:10s} {row['time_s']:7.3f} s "
                  f"it {out.iterations:5d}  |d - d_clarabel| {row['distance_to_clarabel']}",
                  flush=True)  # fmt: skip
    return rows


def sqp_per_backend(backends: list[str]) -> list[dict[str, Any]]:
    """Part 2 (module docstring)."""
    rows = []
    for backend in backends:
        planner = _planner(SHORT, TrajoptSettings(backend=backend))
        t0 = time.perf_counter()
        plan = planner.run()
        elapsed = time.perf_counter() - t0
        row = {
            "backend": backend, "sqp_status": plan.sqp_status,
            "iterations": len(plan.iterations), "planning_time_s": elapsed,
            "qp_time_s": float(sum(r.qp_time for r in plan.iterations)),
            "collocation_energy": plan.collocation_energy,
            "warm_start_energy": plan.warm_start_energy,
            "max_error_position_mm": 1e3 * float(plan.error_position.max()),
            "max_error_orientation_deg": float(np.degrees(plan.error_orientation.max())),
        }  # fmt: skip
        rows.append(row)
        print(f"4 s line, {backend:9s}: {plan.sqp_status} in {row['iterations']} iterations, "
              f"{elapsed:.2f} s (QP {row['qp_time_s']:.2f} s), energy "
              f"{plan.collocation_energy:.1f} (warm start {plan.warm_start_energy:.1f})",
              flush=True)  # fmt: skip
    return rows


def predicted_energy(model, plan) -> float:
    """∫‖B⁺(M*ζ̇_d + n*(ξ_d, ζ_d))‖² dt (trapezoid) of a plan on ``model`` [N²·s]."""
    b = model.thrusters.B_pinv
    f = np.array([b @ model.inverse_dynamics(x, z, zd)
                  for x, z, zd in zip(plan.xi, plan.zeta, plan.zeta_dot, strict=True)])  # fmt: skip
    return float(np.trapezoid(np.sum(f**2, axis=1), plan.time))


def shipped_line() -> dict[str, Any]:
    """Part 3 (module docstring), with the c1 and c2 plans' predicted energy beside it."""
    from dataclasses import replace

    from uvms_opt.planning import build_planner

    planner = _planner()
    t0, c0 = time.perf_counter(), time.process_time()
    plan = planner.run()
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    scenario = load("line")
    closed = {
        v: predicted_energy(
            planner.plan_model,
            build_planner(nominal_model(scenario), replace(scenario.planner, variant=v)).run(),
        )
        for v in ("c1", "c2")
    }
    last = plan.iterations[-1] if plan.iterations else None
    row = {
        "sqp_status": plan.sqp_status, "status": plan.status, "message": plan.message,
        "iterations": len(plan.iterations), "planning_time_s": elapsed, "cpu_time_s": cpu,
        "qp_time_s": float(sum(r.qp_time for r in plan.iterations)),
        "load_average": [round(v, 2) for v in os.getloadavg()],
        "collocation_energy": plan.collocation_energy,
        "predicted_energy": plan.predicted_energy,
        "warm_start_energy": plan.warm_start_energy,
        "closed_form_predicted_energy": closed,
        "kkt_stationarity": None if last is None else last.kkt_stationarity,
        "max_violation": None if last is None else last.max_violation,
        "max_error_position_mm": 1e3 * float(plan.error_position.max()),
        "max_error_orientation_deg": float(np.degrees(plan.error_orientation.max())),
        "per_iteration": [r.as_dict() for r in plan.iterations],
    }  # fmt: skip
    print(f"30 s line: {plan.sqp_status} after {row['iterations']} iterations, {elapsed:.1f} s "
          f"({cpu:.1f} s CPU) (target {TARGET_S:g} s, aim {AIM_S:g} s); predicted energy "
          f"{plan.collocation_energy:.0f} N²s against the warm start's "
          f"{plan.warm_start_energy:.0f}; "
          f"at the samples {plan.predicted_energy:.0f}, the c1 and c2 plans "
          f"{closed['c1']:.0f} and {closed['c2']:.0f}", flush=True)  # fmt: skip
    return row


def variants(name: str = "line", hessians=("exact", "gauss_newton"), iterations=250):
    """Part 4 (module docstring); part 5 on ``name = "circle"``."""
    rows = []
    for hessian in hessians:
        for warm in ("c1_heading_held", "c1"):
            settings = TrajoptSettings(hessian=hessian, warm_start=warm,
                                       max_iterations=iterations)  # fmt: skip
            planner = _planner(settings=settings, name=name)
            t0, c0 = time.perf_counter(), time.process_time()
            plan = planner.run()
            elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
            last = plan.iterations[-1]
            row = {
                "hessian": hessian, "warm_start": warm, "sqp_status": plan.sqp_status,
                "iterations": len(plan.iterations), "planning_time_s": elapsed,
                "cpu_time_s": cpu, "qp_time_s": float(sum(r.qp_time for r in plan.iterations)),
                "load_average": [round(v, 2) for v in os.getloadavg()],
                "objective": last.objective, "collocation_energy": plan.collocation_energy,
                "kkt_stationarity": last.kkt_stationarity, "max_violation": last.max_violation,
                "objective_at_40": plan.iterations[min(39, len(plan.iterations) - 1)].objective,
            }  # fmt: skip
            rows.append(row)
            print(f"{name}, {hessian:12s} from {warm:15s}: {plan.sqp_status} after "
                  f"{row['iterations']} iterations, {elapsed:.1f} s ({cpu:.1f} s CPU), "
                  f"objective {last.objective:.2f}", flush=True)  # fmt: skip
    return rows


def markdown(record: dict[str, Any]) -> str:
    """The results as a page."""
    m = record["machine"]
    lines = [
        "# Trajectory optimization: QP backends and planning time",
        "",
        f"Command: `{record['command']}`  ",
        f"Machine: {m['cpu']}, {m['cores']} cores, pinned to one: {record['pinned']}, "
        f"Python {m['python']}; load average at the start {record['load_average']}",
        "",
        "## Backends on the SQP's QP subproblems (30 s line)",
        "",
        "| subproblem | variables | rows | backend | status | time s | iterations | "
        "stationarity | complementarity | max \\|d − d_clarabel\\| |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in record["backends"]:
        k = r["kkt"] or {}
        dist = "—" if r["distance_to_clarabel"] is None else f"{r['distance_to_clarabel']:.1e}"
        lines.append(
            f"| {r['subproblem']} | {r['n_variables']} | {r['n_rows']} | {r['backend']} | "
            f"{r['status']} | {r['time_s']:.3f} | {r['iterations']} | "
            f"{k.get('stationarity', float('nan')):.1e} | "
            f"{k.get('complementarity', float('nan')):.1e} | {dist} |"
        )
    lines += ["", "## The SQP per backend (4 s line of 0.6 m)", "",
              "| backend | SQP status | iterations | time s | QP s | energy N²s | warm start N²s | "
              "max e_pos mm | max e_ori deg |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in record["sqp"]:
        lines.append(
            f"| {r['backend']} | {r['sqp_status']} | {r['iterations']} | "
            f"{r['planning_time_s']:.2f} | {r['qp_time_s']:.2f} | {r['collocation_energy']:.1f} | "
            f"{r['warm_start_energy']:.1f} | {r['max_error_position_mm']:.3f} | "
            f"{r['max_error_orientation_deg']:.4f} |"
        )
    s = record["line"]
    lines += [
        "", "## The shipped 30 s line, default settings", "",
        f"SQP status `{s['sqp_status']}` after {s['iterations']} iterations in "
        f"{s['planning_time_s']:.1f} s wall, {s['cpu_time_s']:.1f} s CPU (QP "
        f"{s['qp_time_s']:.1f} s; load average {s['load_average']} at the end); target ≤ "
        f"{TARGET_S:g} s on one core, aim {AIM_S:g} s: "
        f"**{'met' if s['cpu_time_s'] <= TARGET_S else 'not met'}** (CPU time). "
        f"Predicted energy {s['collocation_energy']:.0f} N²s (Simpson at the points; "
        f"{s['predicted_energy']:.0f} at the 20 ms samples) against the warm start's "
        f"{s['warm_start_energy']:.0f} (the c1 and c2 plans at their samples: "
        f"{s['closed_form_predicted_energy']['c1']:.0f}, "
        f"{s['closed_form_predicted_energy']['c2']:.0f}); "
        f"last stationarity {s['kkt_stationarity']:.2e}, "
        f"max violation {s['max_violation']:.2e}; sampled end-effector error "
        f"{s['max_error_position_mm']:.3f} mm, {s['max_error_orientation_deg']:.4f} deg.",
        "",
    ]  # fmt: skip
    header = ["| hessian | warm start | SQP status | iterations | wall s | CPU s | QP s | "
              "objective | objective at 40 | energy N²s | stationarity | max violation |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    titles = {"variants": "The 30 s line per Hessian and warm start (up to 250 iterations)",
              "circle": "The circle per warm start (exact Hessian, up to 80 iterations)"}
    for key, title in titles.items():
        lines += [f"## {title}", "", *header]
        lines += [_variant_row(r) for r in record.get(key, [])]
        lines.append("")
    return "\n".join(lines)


def _variant_row(r: dict[str, Any]) -> str:
    return (
        f"| {r['hessian']} | {r['warm_start']} | {r['sqp_status']} | {r['iterations']} | "
        f"{r['planning_time_s']:.1f} | {r['cpu_time_s']:.1f} | {r['qp_time_s']:.1f} | "
        f"{r['objective']:.2f} | {r['objective_at_40']:.1f} | "
        f"{r['collocation_energy']:.1f} | {r['kkt_stationarity']:.1e} | "
        f"{r['max_violation']:.1e} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/trajopt.*")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    pinned = pin_to_one_core()
    load_average = [round(v, 2) for v in os.getloadavg()]
    for hessian in ("exact", "gauss_newton"):  # compile the kernels, untimed
        _planner(SHORT, TrajoptSettings(hessian=hessian)).run(duration=1.0)
    backends = backends_on_subproblems()
    solved_all = [b for b in BACKENDS
                  if "(" not in b and all(r["status"] in ("optimal", "inaccurate")
                                          for r in backends if r["backend"] == b)]  # fmt: skip
    record = {
        "command": COMMAND, "machine": machine_info(), "pinned": pinned,
        "load_average": load_average, "backends": backends, "sqp": sqp_per_backend(solved_all),
        "line": shipped_line(), "variants": variants(),
        "circle": variants("circle", ("exact",), 80),
        "target": {"planning_time_s": TARGET_S, "aim_s": AIM_S},
    }  # fmt: skip
    if args.save:
        results = Path(__file__).parent / "results"
        json_path, md_path = save_record(results, "trajopt", record, markdown(record))
        print(f"wrote {json_path}, {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
