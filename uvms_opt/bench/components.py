"""Latency of one control step by component, and the real-time factor of whole runs.

The same cases as ``benchmarks/bench_model.py``, ``bench_planner.py``,
``bench_hqp.py``, ``bench_control.py``, ``bench_allocation.py`` and
``bench_loop.py`` (inputs from the paper's line scenario, states along its
plan), gathered as library functions for ``uvms-opt bench step`` and
``uvms-opt bench sim``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .timing import Timing, time_callable

__all__ = ["SIM_METHODS", "sim_speed", "step_timings"]

SIM_METHODS: tuple[str, ...] = (
    "proposed_c1", "hinf_ekf_c1", "proposed_c2", "idc_c1", "proposed_pinv",
    "proposed_c1_qp", "proposed_hqp_qp",
)  # fmt: skip
"""The methods of ``uvms-opt compare`` plus the pseudo-inverse planner."""


def _cycle(items: Sequence[Any]) -> Callable[[], Any]:
    state = {"i": -1}

    def nxt() -> Any:
        state["i"] = (state["i"] + 1) % len(items)
        return items[state["i"]]

    return nxt


def step_timings(calls: int = 3000, progress: Callable[[str], None] | None = None) -> list[Timing]:
    """Median and p99 [µs] of one call of each component of a control period.

    Parameters
    ----------
    calls
        Timed calls per component (after ``calls // 10`` untimed ones).
    progress
        Receives one line per component.

    Returns
    -------
    list of Timing
        Named ``"<group>: <what>"`` with group ``model``, ``planner``,
        ``estimator``, ``controller``, ``allocation``, ``plant``.
    """
    from dataclasses import replace

    from ..allocation import PseudoInverseAllocator
    from ..allocation.qp import QPAllocator
    from ..control import ControllerConfig, Reference, build_controller, tracking_errors
    from ..estimation import ExtendedKalmanFilter, StateEstimate, paper_noise
    from ..model import load_model
    from ..planning import Configuration, PlannerConfig, build_planner, load_scenario
    from ..planning.hqp import HQPSettings, build_hqp_planner, solve_stack
    from ..planning.planner import integrate_configuration
    from ..sim import build_method, load, simulate

    rng = np.random.default_rng(7)
    sc = load_scenario("line")
    model = load_model()
    dt = 0.02
    cases: list[tuple[str, Callable[[], object]]] = []

    # --- model
    xi0, _ = model.initial_state()
    xi_m = xi0 + rng.normal(size=model.n_dof) * 0.1
    zeta_m = rng.normal(size=model.n_dof) * 0.2
    tau_m = rng.normal(size=model.n_dof) * 10
    cases.append(("model: forward_dynamics",
                  lambda: model.forward_dynamics(xi_m, zeta_m, tau_m)))  # fmt: skip

    # --- planners (bench_planner.py, bench_hqp.py): states along the closed-form plan
    plans = {}
    for variant in ("pinv", "c2", "c1"):
        planner = build_planner(model, PlannerConfig.from_scenario(sc, variant=variant))
        plan = planner.run()
        plans[variant] = plan
        states = _cycle([(plan.xi[i], float(plan.time[i]), plan.zeta[i - 1])
                         for i in range(1, len(plan.time) - 1)])  # fmt: skip

        def step(planner: Any = planner, states: Callable[[], Any] = states) -> object:
            xi, t, zp = states()
            zeta = planner.velocity(Configuration.of(model, xi), t, zp)
            return integrate_configuration(xi, zeta, planner.dt)

        cases.append((f"planner: closed form {variant}", step))
    config = PlannerConfig.from_scenario(sc, variant="c1")
    strict = build_hqp_planner(model, config)
    hplan = strict.run()  # realistic states: along the HQP plan itself (bench_hqp.py)
    hqp_states = [(hplan.xi[i], float(hplan.time[i]), hplan.zeta[i - 1])
                  for i in range(1, len(hplan.time))]  # fmt: skip
    for mode in ("strict", "weighted"):
        hqp = strict if mode == "strict" else build_hqp_planner(
            model, config, HQPSettings(mode=mode)
        )  # fmt: skip
        states = _cycle(hqp_states)

        def hstep(planner: Any = hqp, states: Callable[[], Any] = states) -> object:
            xi, t, zp = states()
            zeta = planner.velocity(Configuration.of(model, xi), t, zp)
            return integrate_configuration(xi, zeta, planner.dt)

        cases.append((f"planner: HQP {mode}", hstep))
    # the strict step's parts (its profile)
    confs = [(Configuration.of(model, xi), t, zp) for xi, t, zp in hqp_states]
    stacks = [strict.build_stack(c, t, zp) for c, t, zp in confs]
    nconf, nstack = _cycle(hqp_states), _cycle(confs)
    nsolve = _cycle(stacks)
    cases += [
        ("planner: HQP strict part: Configuration.of (FK + J)",
         lambda: Configuration.of(model, nconf()[0])),
        ("planner: HQP strict part: build_stack (targets, M*, n*, rows)",
         lambda: strict.build_stack(*nstack())),
        ("planner: HQP strict part: solve_stack (levels, result)",
         lambda: solve_stack(nsolve(), strict.settings)),
    ]  # fmt: skip
    plan = plans["c1"]

    # --- estimator and controller (bench_control.py)
    k = len(plan.time) // 3
    p = build_planner(model, config).trajectory.evaluate(float(plan.time[k]))
    ref = Reference(
        plan.xi[k], plan.zeta[k], plan.zeta_dot[k], p.position, p.rotation,
        p.velocity, p.acceleration,
    )  # fmt: skip
    xi = plan.xi[k] + rng.normal(0.0, 0.01, model.n_dof)
    zeta = plan.zeta[k] + rng.normal(0.0, 0.01, model.n_dof)
    est = StateEstimate(xi, zeta, disturbance=rng.normal(0.0, 5.0, model.n_dof))
    cfg = ControllerConfig.from_scenario(sc)
    tau = rng.normal(0.0, 5.0, model.n_dof)
    noise = paper_noise()
    ekf = ExtendedKalmanFilter(model, dt, xi0=xi, zeta0=zeta)
    ekf_aug = ExtendedKalmanFilter(model, dt, xi0=xi, zeta0=zeta, augment_disturbance=True)
    zs = [noise.measure(xi, rng) for _ in range(64)]
    nz = _cycle(zs)

    def ekf_step(f: ExtendedKalmanFilter) -> None:
        f.step(nz(), tau)
        f.reset(xi, zeta)

    proposed = build_controller("proposed", model, cfg, dt)
    ctc = build_controller("ctc", model, cfg, dt)
    cfg_priority = replace(cfg, gains=replace(cfg.gains, ee_law="priority"))
    ctc_priority = build_controller("ctc", model, cfg_priority, dt)
    hinf = build_controller("hinf_ekf", model, cfg, dt)
    idc = proposed.idc  # type: ignore[attr-defined]
    fuzzy = proposed.fuzzy  # type: ignore[attr-defined]
    M = model.mass_matrix(xi)
    n_star = model.bias_forces(xi, zeta)
    e = tracking_errors(model, xi, zeta, ref).e
    cases += [
        ("estimator: EKF (18 states)", lambda: ekf_step(ekf)),
        ("estimator: EKF (27 states, disturbance)", lambda: ekf_step(ekf_aug)),
        ("controller: tracking law alone (ctc)", lambda: ctc.compute(0.0, est, ref, tau)),
        ("controller: tracking law, end-effector priority (ctc)",
         lambda: ctc_priority.compute(0.0, est, ref, tau)),
        ("controller: IDC update", lambda: idc.update(M, zeta, n_star, tau)),
        ("controller: fuzzy compensation", lambda: fuzzy.compensation(e, n_star)),
        ("controller: tracking law + IDC + fuzzy (proposed)",
         lambda: proposed.compute(0.0, est, ref, tau)),
        ("controller: H-infinity law", lambda: hinf.compute(0.0, est, ref, tau)),
    ]  # fmt: skip

    # --- allocation (bench_allocation.py): the u_c of a line run
    run = simulate(load("line", {"duration": 10.0}))
    u_c = np.ascontiguousarray(run.u_c)
    th = model.thrusters
    pinv = PseudoInverseAllocator(th)
    qp = QPAllocator(th)
    nu1, nu2 = _cycle(list(u_c)), _cycle(list(u_c))
    cases += [
        ("allocation: pseudo-inverse + clip", lambda: pinv.allocate(nu1())),
        ("allocation: QP (daqp native)", lambda: qp.allocate(nu2())),
    ]

    # --- plant integration: one control period of the true plant (the run's assembly)
    scn = load("line")
    plant = build_method(scn, warm=False).plant
    f_cmd = _cycle(list(np.ascontiguousarray(run.f_command)))
    clock = {"t": 0.0}

    def plant_step() -> None:
        plant.step(clock["t"], f_cmd())
        clock["t"] += scn.dt

    cases.append(("plant: one control period (integration)", plant_step))

    out = []
    for name, fn in cases:
        fn()
        t = time_callable(name, fn, calls=calls, warmup=max(10, calls // 10))
        out.append(t)
        if progress is not None:
            progress(f"{name:52s} median {t.median_us:8.2f} us   p99 {t.p99_us:8.2f} us")
    return out


def sim_speed(
    scenarios: Sequence[Any],
    methods: Sequence[str] = SIM_METHODS,
    runs: int = 3,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Real-time factor (simulated s / wall s) of each method on each scenario.

    Parameters
    ----------
    scenarios
        :class:`~uvms_opt.sim.scenario.Scenario` objects.
    methods
        ``<controller>_<planner>[_<allocator>]`` names (``uvms-opt compare``).
    runs
        Timed runs per method after one untimed (numba caches); the factor of
        the fastest run is reported (a shared machine only ever adds time) with
        the median beside it.

    Returns
    -------
    list of dict
        ``scenario, method, sim_s, wall_min_s, wall_median_s, rtf, rtf_median,
        compute_us_median, status``.
    """
    from ..sim import metrics, simulate
    from ..sim.compare import parse_method

    rows = []
    for sc in scenarios:
        for name in methods:
            ctrl, planner, alloc = parse_method(name)
            simulate(sc, planner, ctrl, alloc)
            walls = []
            for _ in range(runs):
                t0 = time.perf_counter()
                r = simulate(sc, planner, ctrl, alloc)
                walls.append(time.perf_counter() - t0)
            m = metrics(r)
            sim_s = float(m["sim_s"])
            row = {
                "scenario": sc.name, "method": name, "sim_s": sim_s,
                "wall_min_s": float(np.min(walls)), "wall_median_s": float(np.median(walls)),
                "rtf": sim_s / float(np.min(walls)), "rtf_median": sim_s / float(np.median(walls)),
                "compute_us_median": float(m["compute_us_median"]), "status": r.status,
            }  # fmt: skip
            rows.append(row)
            if progress is not None:
                progress(f"{sc.name:8s} {name:18s} {row['rtf']:7.1f}x real time "
                         f"(median run {row['rtf_median']:.1f}x)")  # fmt: skip
    return rows
