"""The whole-path trajectory optimization planner (uvms_opt.planning.trajopt, docs/trajopt.md).

Short horizons only (a 4 s line of 0.6 m; a 2 s QP) to keep the module well
under a minute on one core.
"""

from __future__ import annotations

import subprocess
import sys

import cvxpy as cp
import numpy as np
import pytest
import qpsolvers

from uvms_opt.exceptions import ParameterError
from uvms_opt.planning.trajopt import (
    TrajoptPlan,
    TrajoptSettings,
    build_trajopt_planner,
    solve_qp,
)
from uvms_opt.sim import load, nominal_model

SHORT = {"trajectory": {"accel_time": 1.0, "cruise_time": 2.0, "decel_time": 1.0, "length": 0.6}}


def _planner(changes=None, settings=None):
    scenario = load("line", {**SHORT, **(changes or {})})
    model = nominal_model(scenario)
    payload = (scenario.plant.payload_mass, scenario.plant.payload_net_weight)
    if settings is None:  # as the registry's planner does
        settings = TrajoptSettings.from_table(scenario.table["planner"].get("trajopt"))
    return build_trajopt_planner(model, scenario.planner, settings, payload)


@pytest.fixture(scope="module")
def short_plan() -> TrajoptPlan:
    return _planner().run()


def test_plan_meets_the_end_effector_task_on_the_nominal_model(short_plan):
    plan = short_plan
    assert plan.sqp_status == "optimal", plan.message
    assert plan.status == "ok"
    # at every planning period, between the collocation points included
    assert plan.error_position.max() <= 1e-3
    assert np.degrees(plan.error_orientation.max()) <= 0.1
    assert plan.time[-1] == pytest.approx(4.0)
    assert plan.xi.shape == plan.zeta.shape == plan.zeta_dot.shape == (201, 9)
    # the plan starts where the plant starts, at rest, and keeps the roll
    xi0 = nominal_model(load("line")).initial_state()[0]
    np.testing.assert_allclose(plan.xi[0], xi0, atol=1e-9)
    np.testing.assert_allclose(plan.zeta[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(plan.xi[:, 3], xi0[3], atol=1e-9)
    # the optimized plan predicts less energy than its c1 warm start
    assert plan.collocation_energy < plan.warm_start_energy


def test_zeta_is_consistent_with_xi(short_plan):
    """ζ_d = J_ξ ξ̇_d: integrating ξ̇ = J_ξ⁻¹ ζ_d reproduces ξ_d (trapezoid, 20 ms)."""
    model = nominal_model(load("line"))
    plan = short_plan
    xi_dot = np.array([model.xi_dot(x, z) for x, z in zip(plan.xi, plan.zeta, strict=True)])
    integrated = plan.xi[0] + np.concatenate(
        [np.zeros((1, 9)), np.cumsum(0.5 * (xi_dot[1:] + xi_dot[:-1]) * 0.02, axis=0)]
    )
    assert np.abs(integrated - plan.xi).max() < 1e-3


def test_each_iteration_from_the_c1_warm_start_lowers_the_merit(short_plan):
    steps = [r for r in short_plan.iterations if r.step > 0.0]
    assert len(steps) >= 3
    for r in steps:
        assert r.merit < r.merit_before, r
    # the first iteration starts at the c1 warm start (its energy, the largest) and the
    # objective falls overall; the last record is the KKT point (no step)
    assert steps[0].merit_before > steps[-1].merit
    assert short_plan.iterations[-1].step == 0.0
    assert short_plan.iterations[-1].kkt_stationarity <= TrajoptSettings().kkt_tolerance


def test_qp_subproblem_satisfies_kkt_and_matches_cvxpy():
    planner = _planner()
    problem = planner.problem(duration=2.0)
    x0 = planner.warm_start(problem)
    _, qp = problem.subproblem(x0, proximal=1e2)
    out = solve_qp(qp, TrajoptSettings().backend)  # the default backend
    assert out.status == "optimal"
    kkt = qp.kkt_residuals(out.d, out.z, out.y)
    scale = max(1.0, np.abs(qp.q).max())
    assert kkt["stationarity"] <= 1e-6 * scale
    assert kkt["primal_inequality"] <= 1e-8 and kkt["primal_equality"] <= 1e-8
    assert kkt["dual"] <= 1e-10 and kkt["complementarity"] <= 1e-6 * scale
    # cvxpy on the two-sided form lower ≤ L d ≤ upper
    d = cp.Variable(qp.n_variables)
    rows = qp.row_index
    P = 0.5 * (qp.P + qp.P.T)
    cons = [qp.L[rows] @ d <= qp.upper[rows], qp.L[rows] @ d >= qp.lower[rows], qp.A @ d == qp.b]
    cp.Problem(cp.Minimize(0.5 * cp.quad_form(d, cp.psd_wrap(P)) + qp.q @ d), cons).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10
    )
    assert np.abs(d.value - out.d).max() <= 1e-6 * max(1.0, np.abs(out.d).max())


def test_every_backend_solves_the_same_subproblem():
    planner = _planner()
    problem = planner.problem(duration=2.0)
    _, qp = problem.subproblem(planner.warm_start(problem), proximal=1e2)
    reference = solve_qp(qp, "clarabel").d
    installed = [b for b in ("piqp", "proxqp") if b in qpsolvers.available_solvers]
    assert installed, "neither piqp nor proxqp is installed (both are dependencies)"
    for backend in installed:
        out = solve_qp(qp, backend)
        assert out.status in ("optimal", "inaccurate"), backend
        assert np.abs(out.d - reference).max() <= 1e-4 * max(1.0, np.abs(reference).max())


def test_a_thrust_bound_below_the_holding_effort_is_reported_not_swallowed():
    # 2 N per thruster cannot hold the 9.81 N payload and the restoring forces
    plan = _planner({"plant": {"max_thrust": 2.0}}).run()
    assert plan.sqp_status == "infeasible"
    assert plan.status == "degraded" and not plan.ok
    assert "infeasible" in plan.message and "effort T" in plan.message
    assert plan.summary()["trajopt"]["sqp_status"] == "infeasible"


def test_declared_payload_defaults_to_the_scenario_and_scales_its_weight():
    assert TrajoptSettings().declared_payload(1.0, 9.81) == (1.0, 9.81)
    assert TrajoptSettings(payload_mass=0.5).declared_payload(1.0, 9.81) == (0.5, 4.905)
    assert TrajoptSettings(payload_mass=0.0).declared_payload(1.0, 9.81) == (0.0, 0.0)
    assert TrajoptSettings(payload_mass=2.0, payload_net_weight=3.0).declared_payload(
        1.0, 9.81
    ) == (2.0, 3.0)
    planner = _planner({"planner": {"trajopt": {"payload_mass": 1.5}}})
    assert planner.payload == pytest.approx((1.5, 1.5 * 9.81))
    assert planner.plan_model.params.payload.mass == 1.5


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("knot_spacing", -1.0, "planner.trajopt.knot_spacing: must be in [0.05, 5]"),
        ("actuator_margin", 1.0, "planner.trajopt.actuator_margin"),
        ("backend", "cplex", "planner.trajopt.backend"),
        ("hessian", "newton", "planner.trajopt.hessian: expected one of ['exact', 'gauss_newton']"),
        ("warm_start", "c2", "planner.trajopt.warm_start: expected one of"),
        ("max_iterations", 2.5, "planner.trajopt.max_iterations"),
        ("payload_mass", float("nan"), "planner.trajopt.payload_mass"),
        ("v_max", [1.0, 2.0], "planner.trajopt.v_max"),
        ("no_such_key", 1.0, "planner.trajopt.no_such_key: unknown key"),
    ],
)
def test_bad_settings_are_refused_at_load_naming_the_field(key, value, needle):
    with pytest.raises(ParameterError) as info:
        load("line", {"planner": {"trajopt": {key: value}}})
    assert needle in str(info.value)


def test_the_heading_held_warm_start_holds_psi_and_q1_and_keeps_the_task():
    planner = _planner()
    problem = planner.problem(duration=2.0)
    ev = problem.evaluate(planner.warm_start(problem))
    xi0 = problem.xi0
    np.testing.assert_allclose(ev.xi[:, 5:7], np.broadcast_to(xi0[5:7], (ev.xi.shape[0], 2)),
                               atol=1e-9)  # fmt: skip
    # the vehicle moved so that the end-effector follows the reference (to the spline's
    # fit, 0.25 mm as c1's own; held without the move it is 10.7 mm off)
    assert np.abs(ev.ee_error[:, :3]).max() < 1e-3
    c1 = _planner(settings=TrajoptSettings(warm_start="c1"))
    problem_c1 = c1.problem(duration=2.0)
    assert np.abs(problem_c1.evaluate(c1.warm_start(problem_c1)).xi[:, 5]).max() > 1e-3


def test_each_hessian_and_warm_start_reaches_the_same_kkt_point(short_plan):
    # Gauss–Newton needs 43 iterations here, more than the default 40
    for settings in (TrajoptSettings(hessian="gauss_newton", max_iterations=80),
                     TrajoptSettings(warm_start="c1")):  # fmt: skip
        plan = _planner(settings=settings).run()
        assert plan.sqp_status == "optimal", (settings, plan.message)
        assert plan.collocation_energy == pytest.approx(short_plan.collocation_energy, rel=1e-3)


def test_registered_as_a_planner_and_a_method_name():
    from uvms_opt.sim import PLANNERS
    from uvms_opt.sim.compare import parse_method

    assert "trajopt" in PLANNERS
    assert parse_method("proposed_trajopt") == ("proposed", "trajopt", "pinv")


def test_cli_refuses_a_bad_setting_with_one_line_and_status_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "line"\nname = "bad"\n[planner.trajopt]\nknot_spacing = 0.0\n')
    run = subprocess.run(
        [sys.executable, "-m", "uvms_opt", "plan", "--scenario", str(bad), "--planner",
         "trajopt", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2
    assert "planner.trajopt.knot_spacing" in run.stderr
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_hull_clearance_of_the_initial_arm_and_of_the_plan(short_plan):
    from uvms_opt.planning.trajopt import hull_clearance

    model = nominal_model(load("line"))
    c = hull_clearance(model, model.initial_state()[0])
    # link 1 runs along x_B 0.2 m below the axis: 0.2 − 0.13 (hull radius) − 0.03 (its radius)
    assert c.summary()["link1"] == pytest.approx(0.04, abs=1e-12)
    # the payload hangs 0.2 + 0.3 sin 60° + 0.3 m below the axis at x_B = 0.85 m (within
    # the hull's length): that less the hull's radius
    assert c.summary()["payload"] == pytest.approx(0.5 + 0.15 * np.sqrt(3) - 0.13, abs=1e-9)
    # a configuration that swings the last link up through the hull is caught
    up = model.initial_state()[0].copy()
    up[7], up[8] = np.radians(60.0), np.radians(120.0)
    assert hull_clearance(model, up).minimum < 0.0
    assert set(short_plan.hull_clearance) == {"link1", "link2", "link3", "payload"}
    assert short_plan.summary()["trajopt"]["hull_clearance_m"] == short_plan.hull_clearance


def test_a_run_on_a_plan_that_stopped_early_says_so_in_its_message():
    # one SQP iteration cannot converge: the run is degraded, and its message names the
    # plan's own status instead of only counting every sample as a failed planner step
    from uvms_opt.sim import simulate

    scenario = load("line", {**SHORT, "planner": {"trajopt": {"max_iterations": 1}}})
    result = simulate(scenario, "trajopt")
    assert result.status == "degraded"
    assert result.message.startswith("offline plan degraded: trajopt: max_iterations")
    assert "planner steps failed" in result.message
