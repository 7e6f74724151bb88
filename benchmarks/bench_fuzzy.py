"""Fuzzy compensator: one control step of all eight ρ_i (Tables 1–2), exact centroid.

Run: ``python benchmarks/bench_fuzzy.py [--save]`` (pins itself to one core; with
``--save`` writes ``benchmarks/results/fuzzy.json`` and ``.md``). Target: the
eight ρ_i of one control step (``FuzzyCompensator.gains``) ≤ 20 µs median.
Each timed call uses a fresh random error vector (a pool of 4096, cycled), so
the clip levels and the active rules change from call to call. scikit-fuzzy's
``ControlSystemSimulation`` (one ρ_i per evaluation) is timed over a few calls
for comparison.
"""

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from uvms_opt.bench import machine_info, pin_to_one_core, save_results, time_callable
from uvms_opt.control.fuzzy import (
    _PAIRS,
    LABELS,
    RULE_TABLE,
    FuzzyCompensator,
    _gains_exact,
    mamdani_centroid,
)

TARGET_STEP_US = 20.0
CALLS = 20_000
SKFUZZY_CALLS = 20
N_UNIVERSE = 1001


def _random_errors(rng: np.random.Generator, scales: np.ndarray, n: int) -> np.ndarray:
    """(n, 9) errors: |e|/s spread over [0, 1.5] so saturation and every label occur."""
    return rng.uniform(-1.5, 1.5, size=(n, 9)) * scales


def _cycler(pool: np.ndarray) -> Callable[[], np.ndarray]:
    """Callable returning the next row of ``pool`` on each call."""
    state = [0]
    n = pool.shape[0]

    def nxt() -> np.ndarray:
        state[0] = (state[0] + 1) % n
        return pool[state[0]]

    return nxt


def _skfuzzy_per_eval_us(pairs: np.ndarray) -> float | None:
    """Median wall time [µs] of one scalar scikit-fuzzy evaluation, or None if missing."""
    try:
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl
    except ImportError:
        return None
    u = np.linspace(0.0, 1.0, N_UNIVERSE)
    abc = ([0, 0, 1 / 3], [0, 1 / 3, 2 / 3], [1 / 3, 2 / 3, 1], [2 / 3, 1, 1])
    ei, ej = ctrl.Antecedent(u, "ei"), ctrl.Antecedent(u, "ej")
    rho = ctrl.Consequent(u, "rho", defuzzify_method="centroid")
    for var in (ei, ej, rho):
        for label, p in zip(LABELS, abc, strict=True):
            var[label] = fuzz.trimf(u, p)
    rules = [
        ctrl.Rule(ei[LABELS[a]] & ej[LABELS[b]], rho[LABELS[RULE_TABLE[a][b]]])
        for a in range(4)
        for b in range(4)
    ]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    samples = []
    for a, b in pairs:
        t0 = time.perf_counter_ns()
        sim.input["ei"] = float(a)
        sim.input["ej"] = float(b)
        sim.compute()
        _ = sim.output["rho"]
        samples.append((time.perf_counter_ns() - t0) * 1e-3)
    return float(np.median(samples[1:]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/fuzzy.*")
    args = parser.parse_args()

    pinned = pin_to_one_core()
    machine = machine_info()
    print(
        f"Machine: {machine['cpu']}, {machine['cores']} cores "
        f"(pinned to one: {pinned}), Python {machine['python']}, "
        f"numpy {machine['versions']['numpy']}, numba {machine['versions']['numba']}",
        flush=True,
    )
    rng = np.random.default_rng(2024)
    scales = np.array([0.5, 0.5, 0.5, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3])
    epsilon = np.array([0.1, 0.1, 0.1, 0.0, 0.1, 0.1, 0.05, 0.05, 0.05])
    comp = FuzzyCompensator(np.full(9, 0.8), scales, epsilon)
    disc = FuzzyCompensator(np.full(9, 0.8), scales, epsilon, discretization=N_UNIVERSE)
    pool = _random_errors(rng, scales, 4096)
    delta_hat = rng.normal(size=9) * 20.0
    comp.gains(pool[0])  # compile / load the numba cache
    disc.gains(pool[0])

    e_gains, e_comp, e_kernel, e_disc = (_cycler(pool) for _ in range(4))
    rho_out = np.empty(9)
    params = comp._params  # the kernel's own arguments, for the no-wrapper time
    cases = [
        ("gains: 8 ρ_i, exact (one control step)", lambda: comp.gains(e_gains()), CALLS),
        ("compensation: ρ δ̂ + ε, exact", lambda: comp.compensation(e_comp(), delta_hat), CALLS),
        (
            "numba kernel alone: 8 ρ_i, exact",
            lambda: _gains_exact(e_kernel(), params, _PAIRS, rho_out),
            CALLS,
        ),
        (f"gains: 8 ρ_i, discretized N={N_UNIVERSE}", lambda: disc.gains(e_disc()), 500),
    ]
    timings = []
    for name, fn, calls in cases:
        t = time_callable(name, fn, calls=calls, warmup=max(200, calls // 20))
        timings.append(t)
        print(
            f"{name:44s} median {t.median_us:9.2f} us   p99 {t.p99_us:9.2f} us   ({t.calls} calls)",
            flush=True,
        )
    sk_pairs = rng.uniform(0.0, 1.0, size=(SKFUZZY_CALLS + 1, 2))
    sk_us = _skfuzzy_per_eval_us(sk_pairs)
    ours_one = time_callable(
        "mamdani_centroid: one ρ_i, exact", lambda: mamdani_centroid(0.4, 0.7), calls=CALLS
    )
    print(f"{ours_one.name:44s} median {ours_one.median_us:9.2f} us", flush=True)
    if sk_us is None:
        print("scikit-fuzzy not installed: no comparison", flush=True)
    else:
        print(
            f"scikit-fuzzy ControlSystemSimulation, one ρ_i (N={N_UNIVERSE}, "
            f"{SKFUZZY_CALLS} calls): median {sk_us:9.1f} us  → one control step (8 ρ_i) "
            f"≈ {8 * sk_us / 1e3:.1f} ms, {8 * sk_us / timings[0].median_us:.0f}× the exact step",
            flush=True,
        )
    step = timings[0]
    met = step.median_us <= TARGET_STEP_US
    print(
        f"Target: one control step ≤ {TARGET_STEP_US:.0f} µs median — "
        f"{'met' if met else 'MISSED'} ({step.median_us:.2f} µs)",
        flush=True,
    )
    if args.save:
        sk_row = (
            [f"| scikit-fuzzy, one ρ_i (N={N_UNIVERSE}) | {sk_us:.0f} | | {SKFUZZY_CALLS} |"]
            if sk_us is not None
            else []
        )
        save_results(
            Path(__file__).parent / "results", "fuzzy", "Fuzzy compensator",
            "python benchmarks/bench_fuzzy.py --save", [*timings, ours_one], pinned=pinned,
            target={"step_median_us": TARGET_STEP_US, "met": met},
            target_line=f"Target: one control step ≤ {TARGET_STEP_US:.0f} µs median — "
            f"{'met' if met else 'MISSED'} ({step.median_us:.2f} µs).",
            extra_rows=sk_row, extra={"skfuzzy_per_evaluation_us": sk_us},
        )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
