"""Where one control period's time goes: the components' calls and the EKF kernel's parts.

Run: ``python benchmarks/bench_period_parts.py [--scenario line] [--method proposed_c2]
[--repeats 5] [--save]``. Pinned to one core. Two measurements:

- **components**: ``simulate()``'s loop with the estimator's ``step``, the controller's
  ``compute``, the allocator's ``allocate`` and the plant's ``step`` each wrapped in a
  timer (µs per period, the wrappers' own cost ~0.1 µs included); the rest of the run is
  the loop's Python and the after-loop truth pass;
- **EKF kernel parts**: the compiled pieces of one EKF step (the Jacobian, one RK4 stage,
  the covariance products, the correction, the step) timed in compiled loops, so without
  the numba call's argument handling: the best of 15 rounds of 3000 calls [µs].

``--save`` writes ``benchmarks/results/period_parts.{json,md}``. Numbers in
docs/benchmarks.md ("Issue 16: runs against the code before it").
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from uvms_opt.bench import machine_info, pin_to_one_core, save_record
from uvms_opt.estimation import ekf_kernels as K
from uvms_opt.model.dynamics import dynamics_workspace
from uvms_opt.sim import build_method, load
from uvms_opt.sim.compare import parse_method

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
PARTS = ("estimator", "controller", "allocator", "plant")


def components(scenario: str, method: str, repeats: int) -> dict[str, float]:
    """µs per period of each component's call and of the rest of ``Method.run``."""
    controller, planner, allocator = parse_method(method)
    sc = load(scenario)
    build_method(sc, planner, controller, allocator).run()  # compile, keep the plan
    spent = dict.fromkeys(PARTS, 0.0)
    total, periods = 0.0, 0
    clock = time.perf_counter
    for _ in range(repeats):
        m = build_method(sc, planner, controller, allocator)
        for part, name in zip(PARTS, ("step", "compute", "allocate", "step"), strict=True):
            obj = getattr(m, part)
            call = getattr(obj, name)

            def timed(*a: Any, _call: Any = call, _part: str = part, **k: Any) -> Any:
                t0 = clock()
                out = _call(*a, **k)
                spent[_part] += clock() - t0
                return out

            object.__setattr__(obj, name, timed)
        t0 = clock()
        res = m.run()
        total += clock() - t0
        periods += res.time.shape[0]
    out = {k: v / periods * 1e6 for k, v in spent.items()}
    out["rest"] = total / periods * 1e6 - sum(out.values())
    out["run"] = total / periods * 1e6
    return out


@njit
def _loop_jacobian(n, x, tau, ch, args):  # type: ignore[no-untyped-def]
    for _ in range(n):
        f, _jac = K._derivative_and_jacobian(x, tau, ch, *args)
    return f


@njit
def _loop_stage(n, x, tau, ch, args):  # type: ignore[no-untyped-def]
    m = tau.shape[0]
    ws, j_inv, force = dynamics_workspace(m), np.eye(m), np.empty(m)
    for _ in range(n):
        f = K._derivative_ws(x, tau, ch, *args, ws, j_inv, force)
    return f


@njit
def _loop_covariance(n, phi, cov, q):  # type: ignore[no-untyped-def]
    for _ in range(n):
        p = phi @ cov @ phi.T + q
    return p


@njit
def _loop_correct(n, x, cov, z, r):  # type: ignore[no-untyped-def]
    for _ in range(n):
        a, _cov = K._correct(x, cov, z, r)
    return a


@njit
def _loop_step(n, x, cov, tau, z, q, r, dt, ch, args):  # type: ignore[no-untyped-def]
    for _ in range(n):
        _ok, a, _cov = K._step(x, cov, tau, z, True, q, r, dt, True, ch, *args)
    return a


def ekf_parts(scenario: str, method: str) -> dict[str, float]:
    """Best µs per call of the EKF's compiled pieces at the end state of one run."""
    controller, planner, allocator = parse_method(method)
    m = build_method(load(scenario), planner, controller, allocator)
    m.run()
    est: Any = m.estimator
    x, cov, n_dof = est._x.copy(), est._P.copy(), est._m
    args, ch = est._kernel_args, est.disturbance_channels
    tau, z = np.full(n_dof, 0.1), x[:n_dof].copy()
    phi = np.eye(x.shape[0]) + est.dt * K._derivative_and_jacobian(x, tau, ch, *args)[1]
    calls = {
        "jacobian": (_loop_jacobian, (x, tau, ch, args)),
        "rk4_stage": (_loop_stage, (x, tau, ch, args)),
        "covariance": (_loop_covariance, (phi, cov, est.Q)),
        "correct": (_loop_correct, (x, cov, z, est.R)),
        "step": (_loop_step, (x, cov, tau, z, est.Q, est.R, est.dt, ch, args)),
    }
    out = {}
    for name, (loop, a) in calls.items():
        loop(10, *a)
        rounds = []
        for _ in range(15):
            t0 = time.perf_counter()
            loop(3000, *a)
            rounds.append((time.perf_counter() - t0) / 3000 * 1e6)
        out[name] = min(rounds)
    out["n_state"] = float(x.shape[0])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="line")
    ap.add_argument("--method", default="proposed_c2")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--save", action="store_true")
    args = ap.parse_args()
    pinned = pin_to_one_core()
    comp = components(args.scenario, args.method, args.repeats)
    parts = ekf_parts(args.scenario, args.method)
    lines = [f"# Period parts: {args.method} on {args.scenario} (µs)", "",
             "| component call | µs per period |", "|---|---|"]  # fmt: skip
    lines += [f"| {k} | {v:.1f} |" for k, v in comp.items()]
    lines += ["", "| EKF kernel part (compiled loop, best) | µs per call |", "|---|---|"]
    lines += [f"| {k} | {v:.2f} |" for k, v in parts.items() if k != "n_state"]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.save:
        record = {"command": "python benchmarks/bench_period_parts.py " + " ".join(sys.argv[1:]),
                  "machine": machine_info(), "pinned": pinned, "scenario": args.scenario,
                  "method": args.method, "components_us_per_period": comp,
                  "ekf_parts_us": parts}  # fmt: skip
        save_record(RESULTS, "period_parts", record, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
