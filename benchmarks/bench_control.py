"""One control step per component: EKF, tracking law, IDC, fuzzy, allocation (µs median).

Run: ``python benchmarks/bench_control.py [--save]`` (pins itself to one core; with
``--save`` writes ``benchmarks/results/control.json`` and ``.md``). The inputs are
the paper's line scenario at a state along the run (``uvms_opt/data/scenarios/line.toml``),
so every component does the work it does in the loop. There is no per-component
target; the budget of a whole control period (plant included) is ≈ 400 µs for a
run 50× faster than real time (issue 5, ``benchmarks/bench_loop.py``).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from uvms_opt.allocation import PseudoInverseAllocator
from uvms_opt.bench import machine_info, pin_to_one_core, save_results, time_callable
from uvms_opt.control import ControllerConfig, Reference, build_controller, tracking_errors
from uvms_opt.estimation import ExtendedKalmanFilter, StateEstimate, paper_noise
from uvms_opt.model import load_model
from uvms_opt.planning import PlannerConfig, build_planner, load_scenario

CALLS = 3000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", action="store_true", help="write benchmarks/results/control.*")
    args = parser.parse_args()
    pinned = pin_to_one_core()
    machine = machine_info()
    print(f"Machine: {machine['cpu']}, pinned to one core: {pinned}", flush=True)

    rng = np.random.default_rng(7)
    sc = load_scenario("line")
    model = load_model()
    planner = build_planner(model, PlannerConfig.from_scenario(sc))
    plan = planner.run()
    k = len(plan.time) // 3
    p = planner.trajectory.evaluate(float(plan.time[k]))
    ref = Reference(plan.xi[k], plan.zeta[k], plan.zeta_dot[k], p.position, p.rotation)
    xi = plan.xi[k] + rng.normal(0.0, 0.01, model.n_dof)
    zeta = plan.zeta[k] + rng.normal(0.0, 0.01, model.n_dof)
    est = StateEstimate(xi, zeta, disturbance=rng.normal(0.0, 5.0, model.n_dof))
    cfg = ControllerConfig.from_scenario(sc)
    dt = 0.02
    tau = rng.normal(0.0, 5.0, model.n_dof)
    noise = paper_noise()

    ekf = ExtendedKalmanFilter(model, dt, xi0=xi, zeta0=zeta)
    ekf_aug = ExtendedKalmanFilter(model, dt, xi0=xi, zeta0=zeta, augment_disturbance=True)
    zs = [noise.measure(xi, rng) for _ in range(64)]

    def ekf_step(f: ExtendedKalmanFilter) -> None:
        f.step(zs[rng.integers(64)], tau)
        f.reset(xi, zeta)  # stay at the benchmark state

    proposed = build_controller("proposed", model, cfg, dt)
    ctc = build_controller("ctc", model, cfg, dt)
    hinf = build_controller("hinf_ekf", model, cfg, dt)
    assert proposed.idc is not None and proposed.fuzzy is not None  # type: ignore[attr-defined]
    idc = proposed.idc  # type: ignore[attr-defined]
    fuzzy = proposed.fuzzy  # type: ignore[attr-defined]
    M = model.mass_matrix(xi)
    n = model.bias_forces(xi, zeta)
    e = tracking_errors(model, xi, zeta, ref).e
    alloc = PseudoInverseAllocator(model.thrusters)
    u_c = proposed.compute(0.0, est, ref, tau).u_c

    cases = [
        ("EKF step (18 states): predict + correct", lambda: ekf_step(ekf)),
        ("EKF step (27 states, disturbance)", lambda: ekf_step(ekf_aug)),
        ("tracking errors (16)-(19)", lambda: tracking_errors(model, xi, zeta, ref)),
        ("tracking law (20) alone (ctc)", lambda: ctc.compute(0.0, est, ref, tau)),
        ("IDC update (filter form)", lambda: idc.update(M, zeta, n, tau)),
        ("fuzzy compensation (8 rho_i)", lambda: fuzzy.compensation(e, n)),
        ("proposed: law + IDC + fuzzy", lambda: proposed.compute(0.0, est, ref, tau)),
        ("H-infinity law (42)", lambda: hinf.compute(0.0, est, ref, tau)),
        ("allocation (32): pinv + saturation", lambda: alloc.allocate(u_c)),
    ]
    timings = []
    for name, fn in cases:
        fn()
        t = time_callable(name, fn, calls=CALLS, warmup=200)
        timings.append(t)
        print(f"{name:42s} median {t.median_us:8.2f} us   p99 {t.p99_us:8.2f} us", flush=True)
    if args.save:
        save_results(
            Path(__file__).parent / "results", "control", "Control step per component",
            "python benchmarks/bench_control.py --save", timings, pinned=pinned,
            target={}, target_line="No per-component target (the loop budget: bench_loop.py).",
        )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
