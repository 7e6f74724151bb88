"""QP thruster allocation (docs/model.md §13): µs per allocation and backend.

One allocation per backend, the median, the building of the problem included.

Run: ``python benchmarks/bench_allocation.py [--save]`` (pins itself to one core; with
``--save`` writes ``benchmarks/results/allocation.json`` and ``.md``). The commands
are the u_c of a recorded run (``simulate(load("line"))``, pseudo-inverse allocator),
allocated in their order, so every backend solves the problems that arise in the
loop, warm-started from the previous one as in the loop. ``allocate`` includes
building the problem (q, bounds), the solve, the bound check, clipping and the
result; ``solve`` rows time :func:`uvms_opt.qp.solve` alone on the problems
``build_problem`` returned. Target: ``QPAllocator.allocate`` with the default
backend (daqp, native fast path) ≤ 25 µs median.
"""

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np

from uvms_opt.allocation import PseudoInverseAllocator, QPAllocator
from uvms_opt.bench import Timing, machine_info, pin_to_one_core, save_results, time_callable
from uvms_opt.model import load_model
from uvms_opt.qp import DEFAULT_BACKEND, available_backends, solve
from uvms_opt.sim import load, simulate

TARGET_US = 25.0
BACKENDS = ("daqp", "quadprog", "proxqp", "piqp", "highs", "osqp", "clarabel")
T = TypeVar("T")
FAST_CALLS, SLOW_CALLS = 5000, 600  # per-call times below / above ~0.2 ms


def _cycler(items: Sequence[T]) -> Callable[[], T]:
    """The items in order, cycled (consecutive calls see consecutive commands)."""
    state = [-1]
    n = len(items)

    def nxt() -> T:
        state[0] = (state[0] + 1) % n
        return items[state[0]]

    return nxt


def _run(alloc: QPAllocator, u_c: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Allocate the rows of ``u_c`` in order from a reset: commands (N, 5+n), ok (N,), statuses."""
    alloc.reset()
    out = np.empty((u_c.shape[0], alloc.thrusters.n_inputs))
    ok = np.empty(u_c.shape[0], dtype=bool)
    counts: dict[str, int] = {}
    for k, u in enumerate(u_c):
        res = alloc.allocate(u)
        out[k], ok[k] = res.f_td, res.ok
        counts[res.status] = counts.get(res.status, 0) + 1
    return out, ok, counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/allocation.*")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # backends' deprecation notices, once per call
    pinned = pin_to_one_core()
    machine = machine_info()
    print(f"Machine: {machine['cpu']}, pinned to one core: {pinned}", flush=True)

    run = simulate(load("line"))
    u_c = np.ascontiguousarray(run.u_c)
    th = load_model().thrusters
    raw = u_c @ th.B_pinv.T
    print(
        f"Recorded u_c: line run, {u_c.shape[0]} commands, status {run.status}; "
        f"B⁺u_c saturates in {np.mean(np.any((raw > th.upper) | (raw < th.lower), axis=1)):.1%}",
        flush=True,
    )
    installed = [b for b in BACKENDS if b in available_backends()]
    reference, _, _ = _run(QPAllocator(th), u_c)

    timings: list[Timing] = []
    accuracy: dict[str, float] = {}
    statuses: dict[str, dict[str, int]] = {}

    def record(name: str, fn: Callable[[], object], calls: int) -> Timing:
        t = time_callable(name, fn, calls=calls, warmup=min(200, calls // 5))
        timings.append(t)
        print(f"{name:52s} median {t.median_us:8.2f} us   p99 {t.p99_us:8.2f} us", flush=True)
        return t

    pinv = PseudoInverseAllocator(th)
    nxt = _cycler(u_c)
    record("pinv + clip (32), for comparison", lambda: pinv.allocate(nxt()), FAST_CALLS)
    fast = QPAllocator(th)
    nxt = _cycler(u_c)
    record("build_problem (qpsolvers.Problem)", lambda: fast.build_problem(nxt()), FAST_CALLS)

    default_timing: Timing | None = None
    for backend in installed:
        variants = [(f"{backend} (native fast path)", True)] if backend == "daqp" else []
        variants.append((f"{backend} via qpsolvers", False))
        for label, fast_path in variants:
            alloc = QPAllocator(th, backend, fast_path=fast_path)
            probe = time_callable("probe", lambda a=alloc: a.allocate(u_c[0]), calls=20, warmup=5)
            calls = FAST_CALLS if probe.median_us < 200.0 else SLOW_CALLS
            commands, ok, counts = _run(alloc, u_c)
            accuracy[label] = float(np.max(np.abs(commands[ok] - reference[ok])))
            statuses[label] = counts
            alloc.reset()
            nxt = _cycler(u_c)
            t = record(f"allocate, {label}", lambda a=alloc, n=nxt: a.allocate(n()), calls)
            if backend == DEFAULT_BACKEND and fast_path:
                default_timing = t
        generic = QPAllocator(th, backend, fast_path=False)
        problem = _cycler([generic.build_problem(u) for u in u_c])
        record(
            f"solve alone (uvms_opt.qp.solve), {backend}",
            lambda b=backend, p=problem: solve(p(), b),
            calls,
        )

    # the same default allocator where bounds are active
    for label, kw, commands in (
        ("rate_limit=True", {"rate_limit": True}, u_c),
        ("u_c × 2 (saturating)", {}, 2.0 * u_c),
    ):
        alloc = QPAllocator(th, **kw)
        _, _, counts = _run(alloc, commands)
        statuses[f"daqp (native fast path), {label}"] = counts
        alloc.reset()
        nxt = _cycler(commands)
        name = f"allocate, daqp (native fast path), {label}"
        record(name, lambda a=alloc, n=nxt: a.allocate(n()), FAST_CALLS)

    print("max |F − F_daqp| over the run [N, N·m]:", flush=True)
    for label, err in accuracy.items():
        print(f"  {label:36s} {err:.1e}   statuses {statuses[label]}", flush=True)
    for label, counts in statuses.items():
        if label not in accuracy:
            print(f"  {label:36s} statuses {counts}", flush=True)
    if default_timing is None:
        print(f"{DEFAULT_BACKEND} not installed: no target", flush=True)
        return 1
    met = default_timing.median_us <= TARGET_US
    line = (
        f"Target: one allocation with the default backend ({DEFAULT_BACKEND}, native) ≤ "
        f"{TARGET_US:.0f} µs median, building included — {'met' if met else 'MISSED'} "
        f"({default_timing.median_us:.2f} µs)."
    )
    print(line, flush=True)
    if args.save:
        acc_rows = [
            f"| max \\|F − F_daqp\\| over the run, {k}: {v:.1e} N; statuses {statuses[k]} | | | |"
            for k, v in accuracy.items()
        ]
        save_results(
            Path(__file__).parent / "results", "allocation",
            "QP thruster allocation per backend (u_c of the recorded line run)",
            "python benchmarks/bench_allocation.py --save", timings, pinned=pinned,
            target={"default_allocate_median_us": TARGET_US, "met": met},
            target_line=line, extra_rows=acc_rows,
            extra={"max_abs_diff_vs_daqp": accuracy, "statuses": statuses,
                   "commands": int(u_c.shape[0])},
        )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
