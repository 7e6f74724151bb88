"""The hot paths timed against a former version of the package, paired in one process.

Run: ``python benchmarks/bench_ab.py --before REV [--after REV] [--rows REGEX] [--save]``.
The package at the two git revisions (``--after`` default: the working tree) is
imported as ``uvms_opt_before`` and ``uvms_opt_after`` (its imports are
relative); both versions run the same calls on the same inputs alternately — A
then B, B then A — and the median of the paired differences is reported, which
a shared, noisy machine spoils far less than two benchmark runs one after the
other. One commit's cost: ``--before C~1 --after C``.

Timed (the rows of docs/benchmarks.md, "One control step by component", each
on inputs built the same way as ``uvms-opt bench step`` builds them): the
forward dynamics; the closed-form pinv, c2, c1 steps (FK + J, the resolution,
RK4, on the states of their own line and circle plans); the HQP steps — strict,
weighted, strict without the shortcut — on the states of the strict plan of
the line and the circle (the two versions' plans are checked bit-identical
first, every mode), with the strict step's parts ``Configuration.of``,
``build_stack`` and ``solve_stack``, and ``solve_daqp`` on the level-0 QPs;
the EKF (18 and 27 states), the controllers, the IDC update, the fuzzy
compensation; the two allocators and one period of the plant on the commands
of a recorded line run. The first run compiles the copy's numba kernels (a few
minutes); ``--workdir`` keeps them. ``--save`` writes
``benchmarks/results/ab.json`` and ``.md`` (median paired ratio per row, the
machine, the command). Numbers in docs/benchmarks.md ("Issue 14: against the
code before it") and docs/reliability.md ("Solvers").
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import uvms_opt
from uvms_opt.bench import machine_info, pin_to_one_core
from uvms_opt.io import atomic_write_json, atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def version(rev: str | None, name: str, workdir: Path) -> Any:
    """The package at git revision ``rev`` (None: the working tree) imported as ``name``.

    The copy is refreshed in place (times of modification kept), so the numba
    caches of an unchanged file in ``workdir`` stay valid.
    """
    dest = workdir / name
    if rev is None:
        source = Path(uvms_opt.__file__).parent
    else:
        commit = subprocess.run(["git", "rev-parse", rev], cwd=ROOT, check=True,
                                capture_output=True, text=True).stdout.strip()  # fmt: skip
        source = workdir / f"{name}.{commit[:12]}"
        if not source.exists():
            tree = workdir / f"{name}.src"
            if tree.exists():
                shutil.rmtree(tree)
            tree.mkdir(parents=True)
            archive = subprocess.run(["git", "archive", commit, "uvms_opt"], cwd=ROOT,
                                     check=True, capture_output=True).stdout  # fmt: skip
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
            (tree / "uvms_opt").rename(source)
            shutil.rmtree(tree)
    if dest.exists():
        for old in dest.rglob("*.py"):
            if not (source / old.relative_to(dest)).exists():
                old.unlink()
    shutil.copytree(source, dest, ignore=shutil.ignore_patterns("__pycache__"),
                    dirs_exist_ok=True)  # fmt: skip
    if str(workdir) not in sys.path:
        sys.path.insert(0, str(workdir))
    return importlib.import_module(name)


def paired(a: Callable[[int], object], b: Callable[[int], object], n: int,
           repeats: int) -> tuple[float, float, float]:  # fmt: skip
    """Medians of a and b [µs] and the median of b − a over the pairs, [µs].

    Each input i is timed once per repeat in each version, the two calls
    back to back, A first on even ``i + repeat``, B first on odd: every call
    is its version's first on that input in that round, as in a plan (the
    per-step caches, e.g. the trajectory's, cold alike), and the order's
    effect cancels over the pairs.
    """
    pc = time.perf_counter
    ta: list[float] = []
    tb: list[float] = []
    diff: list[float] = []
    for r in range(repeats):
        for i in range(n):
            if (i + r) % 2 == 0:
                t0 = pc()
                a(i)
                t1 = pc()
                b(i)
                t2 = pc()
                da, db = t1 - t0, t2 - t1
            else:
                t0 = pc()
                b(i)
                t1 = pc()
                a(i)
                t2 = pc()
                db, da = t1 - t0, t2 - t1
            ta.append(da)
            tb.append(db)
            diff.append(db - da)
    return (float(np.median(ta)) * 1e6, float(np.median(tb)) * 1e6,
            float(np.median(diff)) * 1e6)  # fmt: skip


@dataclass(frozen=True)
class Case:
    """One timed row of one version: ``call(i)`` for i < n."""

    name: str
    call: Callable[[int], object]
    n: int


def _cycled(call: Callable[[Any], object], items: list[Any]) -> Callable[[int], object]:
    return lambda i: call(items[i])


class Shared:
    """Inputs both versions are given: the recorded line run's commands, random states."""

    def __init__(self, pkg: Any) -> None:
        sim = importlib.import_module(f"{pkg.__name__}.sim")
        run = sim.simulate(sim.load("line", {"duration": 10.0}))
        self.u_c = [np.array(u) for u in np.ascontiguousarray(run.u_c)]
        self.f_command = [np.array(f) for f in np.ascontiguousarray(run.f_command)]
        rng = np.random.default_rng(7)
        model = pkg.load_model()
        xi0, _ = model.initial_state()
        size = model.n_dof
        self.dynamics = [(xi0 + rng.normal(size=size) * 0.1, rng.normal(size=size) * 0.2,
                          rng.normal(size=size) * 10) for _ in range(64)]  # fmt: skip


def cases(pkg: Any, shared: Shared, want: Callable[[str], bool]) -> tuple[list[Case], dict]:
    """The timed rows of one version of the package, and its plans (checked alike)."""
    name = pkg.__name__

    def mod(sub: str) -> Any:
        return importlib.import_module(f"{name}.{sub}")

    planning, hqp, planner_mod = mod("planning"), mod("planning.hqp"), mod("planning.planner")
    Configuration, PlannerConfig = planning.Configuration, planning.PlannerConfig
    integrate = planner_mod.integrate_configuration
    model = pkg.load_model()
    out: list[Case] = []
    plans: dict[str, Any] = {}

    def add(row: str, call: Callable[[Any], object], items: list[Any]) -> None:
        if want(row):
            out.append(Case(row, _cycled(call, items), len(items)))

    add("model: forward_dynamics", lambda s: model.forward_dynamics(*s), shared.dynamics)

    def stepper(p: Any) -> Callable[[Any], object]:
        def step(s: Any) -> object:
            xi, t, zp = s
            return integrate(xi, p.velocity(Configuration.of(model, xi), t, zp), p.dt)

        return step

    for scenario in ("line", "circle"):
        sc = planning.load_scenario(scenario)
        for variant in ("pinv", "c2", "c1"):
            row = f"{scenario}: planner: closed form {variant}"
            if not want(row):
                continue
            p = planning.build_planner(model, PlannerConfig.from_scenario(sc, variant=variant))
            plan = p.run()
            plans[row] = plan  # issue 14 moved them through q1 = 0: compared, not required equal
            states = [(plan.xi[i], float(plan.time[i]), plan.zeta[i - 1])
                      for i in range(1, len(plan.time) - 1)]  # fmt: skip
            add(row, stepper(p), states)
        cfg = PlannerConfig.from_scenario(sc, variant="c1")
        strict = hqp.build_hqp_planner(model, cfg)
        hplan = strict.run()
        plans[f"{scenario}: planner: HQP strict"] = hplan
        states = [(hplan.xi[i], float(hplan.time[i]), hplan.zeta[i - 1])
                  for i in range(1, len(hplan.time))]  # fmt: skip
        for label, changes in (("strict", {}), ("weighted", {"mode": "weighted"}),
                               ("strict, no shortcut", {"shortcut": False})):  # fmt: skip
            row = f"{scenario}: planner: HQP {label}"
            if not want(row):
                continue
            p = strict if not changes else hqp.build_hqp_planner(
                model, cfg, hqp.HQPSettings(**changes))  # fmt: skip
            if changes:
                plans[row] = p.run()
            add(row, stepper(p), states)
        confs = [(Configuration.of(model, xi), t, zp) for xi, t, zp in states[::5]]
        add(f"{scenario}: HQP strict part: Configuration.of (FK + J)",
            lambda s: Configuration.of(model, s[0]), states[::5])  # fmt: skip
        add(f"{scenario}: HQP strict part: build_stack (targets, M*, n*, rows)",
            lambda c, p=strict: p.build_stack(*c), confs)  # fmt: skip
        stacks = [strict.build_stack(*c) for c in confs]
        add(f"{scenario}: HQP strict part: solve_stack (levels, result)",
            lambda st, p=strict: hqp.solve_stack(st, p.settings), stacks)  # fmt: skip
        add(f"{scenario}: solve_daqp, level-0 QPs", mod("qp.daqp_native").solve_daqp,
            [hqp.build_level(st, 0) for st in stacks])  # fmt: skip

    # --- estimator and controller (uvms_opt.bench.components.step_timings)
    control, estimation = mod("control"), mod("estimation")
    rng = np.random.default_rng(7)
    sc = planning.load_scenario("line")
    config = PlannerConfig.from_scenario(sc, variant="c1")
    c1 = planning.build_planner(model, config)
    plan = c1.run()
    k = len(plan.time) // 3
    ref_point = c1.trajectory.evaluate(float(plan.time[k]))
    p_d = ref_point
    ref = control.Reference(plan.xi[k], plan.zeta[k], plan.zeta_dot[k], p_d.position,
                            p_d.rotation, p_d.velocity, p_d.acceleration)  # fmt: skip
    xi = plan.xi[k] + rng.normal(0.0, 0.01, model.n_dof)
    zeta = plan.zeta[k] + rng.normal(0.0, 0.01, model.n_dof)
    est = estimation.StateEstimate(xi, zeta, disturbance=rng.normal(0.0, 5.0, model.n_dof))
    ccfg = control.ControllerConfig.from_scenario(sc)
    tau = rng.normal(0.0, 5.0, model.n_dof)
    noise = estimation.paper_noise()
    zs = [noise.measure(xi, rng) for _ in range(64)]
    for row, augment in (("estimator: EKF (18 states)", False),
                         ("estimator: EKF (27 states, disturbance)", True)):  # fmt: skip
        f = estimation.ExtendedKalmanFilter(model, 0.02, xi0=xi, zeta0=zeta,
                                            augment_disturbance=augment)  # fmt: skip

        def ekf_step(z: np.ndarray, f: Any = f) -> None:
            f.step(z, tau)
            f.reset(xi, zeta)

        add(row, ekf_step, zs)
    proposed = control.build_controller("proposed", model, ccfg, 0.02)
    ctc = control.build_controller("ctc", model, ccfg, 0.02)
    hinf = control.build_controller("hinf_ekf", model, ccfg, 0.02)
    M = model.mass_matrix(xi)
    n_star = model.bias_forces(xi, zeta)
    e = control.tracking_errors(model, xi, zeta, ref).e
    one = [0]
    for row, call in (
        ("controller: tracking law alone (ctc)", lambda _: ctc.compute(0.0, est, ref, tau)),
        ("controller: IDC update", lambda _: proposed.idc.update(M, zeta, n_star, tau)),
        ("controller: fuzzy compensation", lambda _: proposed.fuzzy.compensation(e, n_star)),
        ("controller: tracking law + IDC + fuzzy (proposed)",
         lambda _: proposed.compute(0.0, est, ref, tau)),
        ("controller: H-infinity law", lambda _: hinf.compute(0.0, est, ref, tau)),
    ):  # fmt: skip
        add(row, call, one * 64)

    # --- allocation and the plant: the commands of a recorded line run
    allocation = mod("allocation")
    th = model.thrusters
    add("allocation: pseudo-inverse + clip", allocation.PseudoInverseAllocator(th).allocate,
        shared.u_c)  # fmt: skip
    add("allocation: QP (daqp native)", allocation.QPAllocator(th).allocate, shared.u_c)
    if want("plant: one control period (integration)"):
        sim = mod("sim")
        scn = sim.load("line")
        if hasattr(sim, "build_method"):
            plant = sim.build_method(scn, warm=False).plant
        else:  # the loop before it was assembled in one place
            plant_mod = mod("sim.plant")
            params = plant_mod.actuation_parameters(mod("model.parameters").load_parameters(),
                                                    scn.plant)  # fmt: skip
            x0, z0 = model.initial_state()
            plant = plant_mod.Plant.from_config(params, scn.plant, scn.dt,
                                                np.random.default_rng(0), x0, z0)  # fmt: skip
        clock = {"t": 0.0}

        def plant_step(f_cmd: np.ndarray) -> None:
            plant.step(clock["t"], f_cmd)
            clock["t"] += scn.dt

        add("plant: one control period (integration)", plant_step, shared.f_command)
    return out, plans


def _same(a: Any, b: Any) -> bool:
    return bool(np.array_equal(a.zeta, b.zeta) and np.array_equal(a.xi, b.xi))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="git revision A")
    parser.add_argument("--after", default=None, help="git revision B (default: working tree)")
    parser.add_argument("--calls", type=int, default=3000,
                        help="timed calls of each version per row (>= 2 per input)")  # fmt: skip
    parser.add_argument("--rows", default=None, help="only rows matching this regex")
    parser.add_argument("--workdir", type=Path, default=None)
    parser.add_argument("--core", type=int, default=0, help="the core to pin to")
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/ab.*")
    args = parser.parse_args()
    pinned = pin_to_one_core(args.core)
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_ab_"))
    old = version(args.before, "uvms_opt_before", workdir)
    new = version(args.after, "uvms_opt_after", workdir)
    pattern = re.compile(args.rows) if args.rows else None

    def want(row: str) -> bool:
        return pattern is None or pattern.search(row) is not None

    print(f"before {args.before}, after {args.after or 'the working tree'} ({workdir})",
          flush=True)  # fmt: skip
    shared = Shared(new)
    rows_b, plans_b = cases(old, shared, want)
    rows_a, plans_a = cases(new, shared, want)
    identical, differences = [], {}
    for key, plan in plans_a.items():
        if _same(plan, plans_b[key]):
            identical.append(key)
        elif key.endswith("HQP strict"):
            raise SystemExit(f"{key}: the two versions plan differently")
        else:
            differences[key] = float(np.max(np.abs(plan.zeta - plans_b[key].zeta)))
    print(f"plans bit-identical: {', '.join(identical)}", flush=True)
    for key, d in differences.items():
        print(f"plans differ: {key}, max |zeta_after - zeta_before| = {d:.3g}", flush=True)
    results = []
    for before, after in zip(rows_b, rows_a, strict=True):
        n = before.n
        before.call(0), after.call(0)  # first calls out of the timing
        repeats = max(2, round(args.calls / n))
        b_us, a_us, d = paired(before.call, after.call, n, repeats)
        row = {"name": before.name, "before_us": b_us, "after_us": a_us, "paired_diff_us": d,
               "paired_ratio": 1.0 + d / b_us, "calls": n * repeats}  # fmt: skip
        results.append(row)
        print(f"{before.name:62s} before {b_us:8.2f} us  after {a_us:8.2f} us  "
              f"paired diff {d:+7.2f} us ({d / b_us * 100:+5.1f} %)", flush=True)  # fmt: skip
    worst = max(results, key=lambda r: r["paired_ratio"])
    slowest = (worst["paired_ratio"] - 1.0) * 100.0
    print(f"slowest row against before: {worst['name']} ({slowest:+.1f} %)")
    if args.save:
        argv = sys.argv[1:]
        if "--workdir" in argv:  # a local cache, not part of what was measured
            k = argv.index("--workdir")
            argv = argv[:k] + argv[k + 2 :]
        command = "python benchmarks/bench_ab.py " + " ".join(argv)
        save(command, args, pinned, results, identical, differences)
    return 0


def save(command: str, args: argparse.Namespace, pinned: bool, results: list[dict],
         plans: list[str], differences: dict[str, float]) -> None:  # fmt: skip
    """``benchmarks/results/ab.json`` and ``ab.md``."""
    machine = machine_info()
    record = {"command": command, "before": args.before, "after": args.after or "working tree",
              "machine": machine, "pinned_to_one_core": pinned, "load_average": os.getloadavg(),
              "plans_bit_identical": plans,
              "plans_max_zeta_difference": differences,
              "rows": results}  # fmt: skip
    atomic_write_json(RESULTS / "ab.json", record)
    v = machine["versions"]
    lines = [
        f"# Paired A/B: {args.before} against {args.after or 'the working tree'}", "",
        f"Command: `{command}`  ",
        f"Machine: {machine['cpu']}, {machine['cores']} cores, pinned to one: {pinned}, "
        f"Python {machine['python']}, numpy {v['numpy']}, numba {v['numba']}; load average "
        f"{', '.join(f'{x:.1f}' for x in record['load_average'])} (1, 5, 15 min) at the end",
        "",
        "Paired ratio: 1 + (median of the paired differences) / (median before); < 1 is faster.",
        "",
        "| row | before µs | after µs | paired diff µs | paired ratio | calls |",
        "|---|---|---|---|---|---|",
        *(f"| {r['name']} | {r['before_us']:.2f} | {r['after_us']:.2f} | "
          f"{r['paired_diff_us']:+.2f} | {r['paired_ratio']:.3f} | {r['calls']} |"
          for r in results), "",
        f"Plans bit-identical in both versions: {', '.join(plans) or 'none'}.",
        *(f"Plans that differ: {key}, max |ζ_after − ζ_before| = {d:.3g}."
          for key, d in differences.items()), "",
    ]  # fmt: skip
    atomic_write_text(RESULTS / "ab.md", "\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
