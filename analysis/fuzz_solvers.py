"""Fuzz the QP entry points and the HQP step with NaN, ±inf and huge inputs; count the outcomes.

``python analysis/fuzz_solvers.py --calls 5000 --out docs/data/fuzz_solvers.json``
makes ``--calls`` calls, round-robin over the entry points: :func:`uvms_opt.qp.solve`
with every installed backend, ``solve_daqp``, ``DaqpBoxModel``, the QP allocator
(daqp native and through qpsolvers), the pseudo-inverse allocator, and
:meth:`HierarchicalPlanner.step` of the line and circle scenarios (strict,
strict without the shortcut, weighted, strict without relaxation). Each input is
random (convex QPs, random UVMS states and disturbance estimates) with 0 to 2
entries replaced by NaN, ±inf, ±1e300, 1e154, 1e149, 1e40 or 1e-300. Counted per
entry point, with checks of the script's own (not the library's):

- ``tracebacks``: an exception that is not one of the library's
  (:class:`~uvms_opt.exceptions.UvmsError`);
- ``nonfinite_called_optimal``: ``optimal`` (``ok``/``saturated`` for an
  allocation, ``optimal``/``relaxed`` for the HQP) with a non-finite x, F_td or ζ;
- ``infeasible_called_optimal``: ``optimal`` with a point that violates the
  problem's constraints beyond 1e-6 (a NaN residual counts as a violation; for
  the HQP, the step's stack built again from the same inputs);
- ``nonfinite_result``: any result with a non-finite F_td or ζ_d, whatever its status;
- ``out_of_range_not_refused``: an input with NaN or an entry beyond ±1e150
  (where no bound is meant) whose status is not ``invalid input: …``.

Seeded: the same command gives the same counts. ``--backends`` restricts the
qpsolvers backends (a run on older code without the input checks needs
``--backends`` without proxqp: it iterates for minutes on P = 1e300).
``tests/test_qp_nan.py`` and ``tests/test_hqp_nan.py`` run the same checks as
bounded hypothesis tests. docs/reliability.md, "Solvers".
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers

import uvms_opt
from uvms_opt.allocation import PseudoInverseAllocator, QPAllocator
from uvms_opt.exceptions import UvmsError
from uvms_opt.planning import Configuration, PlannerConfig, load_scenario
from uvms_opt.planning.hqp import HQPSettings, build_hqp_planner
from uvms_opt.qp import available_backends, solve
from uvms_opt.qp.daqp_native import DaqpBoxModel, solve_daqp

SPECIALS = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e154, 1e149, 1e40, 1e-300)
LIMIT = 1e150  # the largest magnitude a solver is to be handed (its square is finite)
TOL = 1e-6


class Outcome:
    """The counts of one entry point."""

    def __init__(self) -> None:
        self.calls = 0
        self.statuses: Counter[str] = Counter()
        self.tracebacks: Counter[str] = Counter()
        self.library_errors: Counter[str] = Counter()
        self.nonfinite_called_optimal = 0
        self.infeasible_called_optimal = 0
        self.nonfinite_result = 0
        self.out_of_range_not_refused = 0
        self.max_call_s = 0.0

    def record(self) -> dict[str, Any]:
        """The counts as JSON."""
        return {
            "calls": self.calls,
            "statuses": dict(sorted(self.statuses.items())),
            "tracebacks": sum(self.tracebacks.values()),
            "traceback_kinds": dict(self.tracebacks.most_common()),
            "library_errors": dict(self.library_errors.most_common()),
            "nonfinite_called_optimal": self.nonfinite_called_optimal,
            "infeasible_called_optimal": self.infeasible_called_optimal,
            "nonfinite_result": self.nonfinite_result,
            "out_of_range_not_refused": self.out_of_range_not_refused,
            "max_call_s": round(self.max_call_s, 4),
        }


def _kind(status: str) -> str:
    return status.split(":")[0]


def _bad(a: np.ndarray | None, side: str = "both") -> bool:
    """NaN, or beyond ±LIMIT where no bound is meant (side: "upper" h/ub, "lower" lb)."""
    if a is None:
        return False
    v = np.asarray(a, dtype=float)
    if np.isnan(v).any():
        return True
    if side == "upper":
        return bool((v < -LIMIT).any())
    if side == "lower":
        return bool((v > LIMIT).any())
    return bool((np.abs(v) > LIMIT).any())


def _poke(rng: np.random.Generator, arrays: dict[str, np.ndarray]) -> None:
    """Replace 0 to 2 entries of the arrays by special values, in place."""
    names = [k for k, v in arrays.items() if v is not None and v.size]
    for _ in range(int(rng.integers(0, 3))):
        a = arrays[names[int(rng.integers(len(names)))]]
        a.flat[int(rng.integers(a.size))] = SPECIALS[int(rng.integers(len(SPECIALS)))]


def random_qp(rng: np.random.Generator, equalities: bool) -> qpsolvers.Problem:
    """A small convex QP with 0 to 2 special entries."""
    n = int(rng.integers(1, 7))
    m = int(rng.integers(0, 7))
    p = int(rng.integers(0, 3)) if equalities else 0
    L = rng.normal(size=(n, n))
    fields: dict[str, Any] = {
        "P": L @ L.T + rng.choice([0.0, 1e-3, 1.0]) * np.eye(n),
        "q": rng.normal(size=n) * 10.0,
        "G": rng.normal(size=(m, n)) if m else None,
        "h": rng.normal(size=m) + 1.0 if m else None,
        "A": rng.normal(size=(p, n)) if p else None,
        "b": rng.normal(size=p) if p else None,
        "lb": -rng.uniform(0.0, 5.0, n) if rng.random() < 0.6 else None,
        "ub": rng.uniform(0.0, 5.0, n) if rng.random() < 0.6 else None,
    }
    _poke(rng, fields)
    return qpsolvers.Problem(**fields)


def _qp_violation(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    parts = [np.zeros(1)]
    if problem.G is not None:
        parts.append(problem.G @ x - problem.h)
    if problem.A is not None:
        parts.append(np.abs(problem.A @ x - problem.b))
    if problem.lb is not None:
        parts.append(problem.lb - x)
    if problem.ub is not None:
        parts.append(x - problem.ub)
    with np.errstate(all="ignore"):
        r = np.concatenate(parts)
    return math.inf if np.isnan(r).any() else float(r.max())


def _qp_out_of_range(problem: qpsolvers.Problem) -> bool:
    return any(_bad(getattr(problem, k)) for k in ("P", "q", "G", "A", "b")) or (
        _bad(problem.h, "upper") or _bad(problem.ub, "upper") or _bad(problem.lb, "lower")
    )


def check_qp(out: Outcome, problem: qpsolvers.Problem, x: np.ndarray | None, status: str) -> None:
    """Count a QP's outcome (x and status) against the script's own checks."""
    if status == "optimal":
        if x is None or not np.all(np.isfinite(x)):
            out.nonfinite_called_optimal += 1
        elif not _qp_violation(problem, x) <= TOL:
            out.infeasible_called_optimal += 1
    if _qp_out_of_range(problem) and _kind(status) != "invalid input":
        out.out_of_range_not_refused += 1


def qp_call(backend: str) -> Callable[[np.random.Generator, Outcome], None]:
    def call(rng: np.random.Generator, out: Outcome) -> None:
        problem = random_qp(rng, equalities=True)
        res = solve(problem, backend)
        out.statuses[_kind(res.status)] += 1
        check_qp(out, problem, res.x, res.status)

    return call


def daqp_call(rng: np.random.Generator, out: Outcome) -> None:
    problem = random_qp(rng, equalities=False)
    res = solve_daqp(problem)
    out.statuses[_kind(res.status)] += 1
    check_qp(out, problem, res.x, res.status)


def box_call(rng: np.random.Generator, out: Outcome) -> None:
    n = int(rng.integers(1, 7))
    L = rng.normal(size=(n, n))
    box = DaqpBoxModel(L @ L.T + np.eye(n), -np.ones(n), np.ones(n))
    f = rng.normal(size=n) * 3.0
    lb, ub = -rng.uniform(0.0, 2.0, n), rng.uniform(0.0, 2.0, n)
    arrays = {"f": f, "lb": lb, "ub": ub}
    _poke(rng, arrays)
    box.f[:] = f
    given = rng.random() < 0.5
    x, status = box.solve(lb, ub) if given else box.solve()
    out.statuses[_kind(status)] += 1
    problem = qpsolvers.Problem(np.eye(n), f, lb=lb if given else -np.ones(n),
                                ub=ub if given else np.ones(n))  # fmt: skip
    check_qp(out, problem, x, status)


def allocator_call(make: Callable[[], Any]) -> Callable[[np.random.Generator, Outcome], None]:
    state: dict[str, Any] = {}

    def call(rng: np.random.Generator, out: Outcome) -> None:
        if "alloc" not in state or rng.random() < 0.05:
            state["alloc"] = make()
        alloc = state["alloc"]
        th = alloc.thrusters
        u = rng.normal(size=th.B.shape[0]) * float(rng.choice([3.0, 30.0, 300.0]))
        _poke(rng, {"u_c": u})
        res = alloc.allocate(u)
        out.statuses[_kind(res.status)] += 1
        finite = bool(np.all(np.isfinite(res.f_td)))
        if not finite:
            out.nonfinite_result += 1
        if res.ok and not finite:
            out.nonfinite_called_optimal += 1
        elif res.ok and (np.any(res.f_td < th.lower) or np.any(res.f_td > th.upper)):
            out.infeasible_called_optimal += 1
        if not np.all(np.isfinite(u)) and _kind(res.status) != "invalid input":
            out.out_of_range_not_refused += 1

    return call


def _stack_violation(planner: Any, xi: np.ndarray, t: float, zp: np.ndarray,
                     dh: np.ndarray, zeta: np.ndarray) -> float:  # fmt: skip
    """The step's hard-constraint violation at ζ, on its stack built again (inf if NaN)."""
    with np.errstate(all="ignore"):
        try:
            stack = planner.build_stack(Configuration.of(planner.model, xi), t, zp, dh)
        except Exception:  # inputs the stack cannot be built from: nothing to be feasible to
            return math.inf
        x = zeta[stack.coordinates]
        r = np.concatenate([np.zeros(1), stack.lb - x, x - stack.ub, stack.G @ x - stack.h])
    return math.inf if np.isnan(r).any() else float(r.max())


def hqp_call(planners: list[Any]) -> Callable[[np.random.Generator, Outcome], None]:
    def call(rng: np.random.Generator, out: Outcome) -> None:
        planner = planners[int(rng.integers(len(planners)))]
        xi = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-0.6, 0.6, 3) * [1, 1, 5],
                             rng.uniform(-2, 2, 3)])  # fmt: skip
        zp = rng.normal(size=9) * float(rng.choice([0.01, 0.1, 1.0]))
        dh = rng.normal(size=9) * float(rng.choice([1.0, 10.0, 100.0]))
        t = np.array([rng.uniform(0.0, 30.0)])
        _poke(rng, {"xi": xi, "zeta_prev": zp, "delta_hat": dh, "t": t})
        zeta, res = planner.step(xi, float(t[0]), zp, dh)
        out.statuses[_kind(res.status)] += 1
        finite = bool(np.all(np.isfinite(zeta)))
        if not finite:
            out.nonfinite_result += 1
        if res.status in ("optimal", "relaxed") and not finite:
            out.nonfinite_called_optimal += 1
        elif res.status == "optimal" and not (
            _stack_violation(planner, xi, float(t[0]), zp, dh, zeta) <= TOL
        ):
            out.infeasible_called_optimal += 1
        bad = _bad(xi) or _bad(zp) or _bad(dh) or not math.isfinite(float(t[0]))
        if bad and _kind(res.status) != "invalid input":
            out.out_of_range_not_refused += 1

    return call


def entry_points(backends: list[str]) -> dict[str, Callable[[np.random.Generator, Outcome], None]]:
    """Every entry point fuzzed, by name."""
    model = uvms_opt.load_model()
    th = model.thrusters
    other = next((b for b in backends if b != "daqp"), "daqp")
    planners = []
    for scenario in ("line", "circle"):
        cfg = PlannerConfig.from_scenario(load_scenario(scenario), variant="c1")
        for s in (HQPSettings(), HQPSettings(shortcut=False), HQPSettings(mode="weighted"),
                  HQPSettings(relax=False)):  # fmt: skip
            planners.append(build_hqp_planner(model, cfg, s))
    calls: dict[str, Callable[[np.random.Generator, Outcome], None]] = {
        f"qp.solve[{b}]": qp_call(b) for b in backends
    }
    calls["solve_daqp"] = daqp_call
    calls["DaqpBoxModel"] = box_call
    calls["QPAllocator[daqp native]"] = allocator_call(lambda: QPAllocator(th))
    calls[f"QPAllocator[{other}]"] = allocator_call(lambda: QPAllocator(th, other))
    calls["QPAllocator[daqp, rate limit]"] = allocator_call(
        lambda: QPAllocator(th, rate_limit=True)
    )
    calls["PseudoInverseAllocator"] = allocator_call(lambda: PseudoInverseAllocator(th))
    hqp = hqp_call(planners)
    for k in range(max(1, len(calls) * 2 // 3)):  # about 40 % of the calls: HQP steps
        calls[f"HierarchicalPlanner.step #{k}"] = hqp
    return calls


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=20261218)
    parser.add_argument("--backends", default=None, help="comma-separated (default: installed)")
    parser.add_argument("--out", type=Path, default=None, help="JSON of the counts")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    backends = args.backends.split(",") if args.backends else list(available_backends())
    calls = entry_points(backends)
    names = list(calls)
    outcomes: dict[str, Outcome] = {}
    rng = np.random.default_rng(args.seed)
    t_start = time.perf_counter()
    for i in range(args.calls):
        name = names[i % len(names)]
        key = "HierarchicalPlanner.step" if name.startswith("HierarchicalPlanner.step") else name
        out = outcomes.setdefault(key, Outcome())
        out.calls += 1
        t0 = time.perf_counter()
        try:
            calls[name](rng, out)
        except UvmsError as exc:  # the library's own, documented errors
            out.library_errors[type(exc).__name__] += 1
        except Exception as exc:
            last = traceback.extract_tb(exc.__traceback__)[-1]
            where = f"{Path(last.filename).name}:{last.lineno}"
            out.tracebacks[f"{type(exc).__name__} at {where}: {str(exc)[:80]}"] += 1
        out.max_call_s = max(out.max_call_s, time.perf_counter() - t0)
    wall = time.perf_counter() - t_start
    per = {k: v.record() for k, v in outcomes.items()}
    keys = ("tracebacks", "nonfinite_called_optimal", "infeasible_called_optimal",
            "nonfinite_result", "out_of_range_not_refused")  # fmt: skip
    totals = {"calls": sum(r["calls"] for r in per.values())}
    totals.update({k: sum(r[k] for r in per.values()) for k in keys})
    print(f"{'entry point':32s} {'calls':>6s} " + " ".join(f"{k[:14]:>14s}" for k in keys))
    for name, r in per.items():
        print(f"{name:32s} {r['calls']:6d} " + " ".join(f"{r[k]:14d}" for k in keys))
    print(f"{'total':32s} {totals['calls']:6d} " + " ".join(f"{totals[k]:14d}" for k in keys))
    print(f"wall {wall:.1f} s", flush=True)
    if args.out is not None:
        record = {
            "command": "python analysis/fuzz_solvers.py " + " ".join(sys.argv[1:]),
            "seed": args.seed,
            "backends": backends,
            "specials": [repr(v) for v in SPECIALS],
            "wall_s": round(wall, 1),
            "totals": totals,
            "entry_points": per,
            "version": uvms_opt.__version__,
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(record, indent=1, sort_keys=False)
        tmp = args.out.with_suffix(".json.tmp")
        tmp.write_text(text + "\n", encoding="utf-8")
        tmp.replace(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
