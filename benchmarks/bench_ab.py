"""The hot paths timed against a former version of some files, paired in one process.

Run: ``python benchmarks/bench_ab.py --before REV [--after REV]``. The package at
the two git revisions (``--after`` default: the working tree) is imported as
``uvms_opt_before`` and ``uvms_opt_after`` (its imports are relative); both
versions run the same calls alternately — A then B, B then A — and the median
of the paired differences is reported, which a shared, noisy machine spoils
far less than two benchmark runs one after the other. One commit's cost:
``--before C~1 --after C``.
Timed: the strict HQP planning step as ``bench_hqp.py`` times it (FK + J, the
stack, the levels, RK4), on the states of the line and circle plans (the two
versions' plans are checked bit-identical first); ``solve_daqp`` on the
planner's level-0 QPs; ``QPAllocator.allocate`` (daqp native) and the
pseudo-inverse allocator on the commands of a recorded line run. The first run
compiles the copy's numba kernels (about a minute); ``--workdir`` keeps them.
Numbers in docs/reliability.md ("Solvers").
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import uvms_opt
from uvms_opt.bench import pin_to_one_core

ROOT = Path(__file__).resolve().parents[1]


def version(rev: str | None, name: str, workdir: Path) -> Any:
    """The package at git revision ``rev`` (None: the working tree) imported as ``name``."""
    dest = workdir / name
    if dest.exists():
        shutil.rmtree(dest)
    if rev is None:
        package = Path(uvms_opt.__file__).parent
        shutil.copytree(package, dest, ignore=shutil.ignore_patterns("__pycache__"))
    else:
        tree = workdir / f"{name}.src"
        if tree.exists():
            shutil.rmtree(tree)
        tree.mkdir(parents=True)
        archive = subprocess.run(["git", "archive", rev, "uvms_opt"], cwd=ROOT, check=True,
                                 capture_output=True).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        (tree / "uvms_opt").rename(dest)
        shutil.rmtree(tree)
    if str(workdir) not in sys.path:
        sys.path.insert(0, str(workdir))
    return importlib.import_module(name)


def paired(a: Callable[[Any], object], b: Callable[[Any], object], items: Sequence[Any],
           repeats: int) -> tuple[float, float, float]:  # fmt: skip
    """Medians of a and b [µs] and the median of b − a over pairs run in both orders."""
    pc = time.perf_counter
    ta: list[float] = []
    tb: list[float] = []
    diff: list[float] = []
    for _ in range(repeats):
        for item in items:
            t0 = pc()
            a(item)
            t1 = pc()
            b(item)
            t2 = pc()
            ta.append(t1 - t0)
            tb.append(t2 - t1)
            diff.append((t2 - t1) - (t1 - t0))
            t0 = pc()
            b(item)
            t1 = pc()
            a(item)
            t2 = pc()
            tb.append(t1 - t0)
            ta.append(t2 - t1)
            diff.append((t1 - t0) - (t2 - t1))
    return (float(np.median(ta)) * 1e6, float(np.median(tb)) * 1e6,
            float(np.median(diff)) * 1e6)  # fmt: skip


def report(name: str, result: tuple[float, float, float]) -> None:
    before, after, d = result
    print(f"{name:44s} before {before:8.2f} us  after {after:8.2f} us  "
          f"paired diff {d:+7.2f} us ({d / before * 100:+5.1f} %)", flush=True)  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="git revision A")
    parser.add_argument("--after", default=None, help="git revision B (default: working tree)")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    pin_to_one_core()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_ab_"))
    old = version(args.before, "uvms_opt_before", workdir)
    new_pkg = version(args.after, "uvms_opt_after", workdir)
    import uvms_opt_before.planning.hqp as hqp_b
    import uvms_opt_before.planning.planner as planner_b
    from uvms_opt_after.allocation import PseudoInverseAllocator, QPAllocator
    from uvms_opt_after.planning import Configuration, PlannerConfig, load_scenario
    from uvms_opt_after.planning.hqp import build_hqp_planner, build_level
    from uvms_opt_after.planning.planner import integrate_configuration
    from uvms_opt_after.qp.daqp_native import solve_daqp
    from uvms_opt_after.sim import load, simulate
    from uvms_opt_before.allocation import PseudoInverseAllocator as PinvB
    from uvms_opt_before.allocation import QPAllocator as QPB
    from uvms_opt_before.planning import Configuration as ConfB
    from uvms_opt_before.planning import PlannerConfig as CfgB
    from uvms_opt_before.planning import load_scenario as load_b
    from uvms_opt_before.qp.daqp_native import solve_daqp as daqp_b

    model, model_b = new_pkg.load_model(), old.load_model()
    print(f"before {args.before}, after {args.after or 'the working tree'} ({workdir})",
          flush=True)  # fmt: skip
    for scenario in ("line", "circle"):
        new = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario(scenario),
                                                                   variant="c1"))  # fmt: skip
        former = hqp_b.build_hqp_planner(
            model_b, CfgB.from_scenario(load_b(scenario), variant="c1")
        )
        plan, plan_b = new.run(), former.run()
        if not (np.array_equal(plan.zeta, plan_b.zeta) and np.array_equal(plan.xi, plan_b.xi)):
            raise SystemExit(f"{scenario}: the two versions plan differently")
        states = [(plan.xi[i], plan.time[i], plan.zeta[i - 1]) for i in range(1, len(plan.time))]

        def step_a(s: Any, p: Any = former) -> object:
            xi, t, zp = s
            zeta = p.velocity(ConfB.of(model_b, xi), t, zp)
            return planner_b.integrate_configuration(xi, zeta, p.dt)

        def step_b(s: Any, p: Any = new) -> object:
            xi, t, zp = s
            return integrate_configuration(xi, p.velocity(Configuration.of(model, xi), t, zp),
                                           p.dt)  # fmt: skip

        report(f"{scenario} HQP strict step", paired(step_a, step_b, states, args.repeats))
        levels = [build_level(new.build_stack(Configuration.of(model, xi), t, zp), 0)
                  for xi, t, zp in states[::5]]  # fmt: skip
        report(f"{scenario} solve_daqp, level-0 QPs",
               paired(daqp_b, solve_daqp, levels, args.repeats * 5))  # fmt: skip
    u_c = list(np.ascontiguousarray(simulate(load("line")).u_c))
    th, th_b = model.thrusters, model_b.thrusters
    for name, a_make, b_make in (
        ("QPAllocator.allocate (daqp native)", lambda: QPB(th_b), lambda: QPAllocator(th)),
        ("PseudoInverseAllocator.allocate", lambda: PinvB(th_b),
         lambda: PseudoInverseAllocator(th)),
    ):  # fmt: skip
        alloc_a, alloc_b = a_make(), b_make()
        report(name, paired(alloc_a.allocate, alloc_b.allocate, u_c, args.repeats))
    return 0


if __name__ == "__main__":
    sys.exit(main())
