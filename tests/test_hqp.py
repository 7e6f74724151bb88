"""The hierarchical QP planner (docs/model.md §8, §13): closed-form equivalence, strict priority,
cross-checks (cvxpy, every installed backend), relaxation, hard constraints."""

import numpy as np
import pytest
import qpsolvers

import uvms_opt
from uvms_opt.planning import (
    ClosedFormResolver,
    ClosedLoopPlanner,
    Configuration,
    PlannerConfig,
    load_scenario,
)
from uvms_opt.planning.hqp import (
    HQPSettings,
    LevelProblem,
    build_hqp_planner,
    build_level,
    build_weighted,
    closed_form_equivalent,
    hqp_metric,
    solve_stack,
)
from uvms_opt.qp import available_backends, solve
from uvms_opt.qp.daqp_native import solve_daqp

# Largest |Δζ| against daqp for each backend (their options in uvms_opt.qp.solve).
BACKEND_TOL = {"daqp": 1e-9, "quadprog": 1e-8, "proxqp": 2e-5, "osqp": 1e-3, "clarabel": 2e-5}


def config(scenario="line", variant="c1", **overrides):
    return PlannerConfig.from_scenario(load_scenario(scenario), variant=variant, **overrides)


def closed_form_twin(model, hqp, variant, metric):
    """The closed-form planner over the very task objects of ``hqp``, with W = metric."""
    resolver = ClosedFormResolver(variant, model.thrusters.actuated, metric)
    return ClosedLoopPlanner(model, resolver, hqp.primary, hqp.secondary, hqp.self_motion, hqp.dt)


def well_conditioned(model, xi, index):
    # Next to q1 = 0 the roll-free J loses a rank; there the pseudo-inverse cut decides
    # (the closed form cuts J W^{-1} Jᵀ, the QP Jᵀ J), so compare away from it.
    s = np.linalg.svd(model.jacobian(xi)[:, index], compute_uv=False)
    return s[-1] > 1e-3 * s[0]


def spd_metric(rng, n=9):
    a = rng.normal(size=(n, n))
    return a @ a.T / n + np.diag(rng.uniform(0.2, 1.0, n))


def joint_limits(model):
    joints = model.params.manipulator.joints
    return np.array([j.lower for j in joints]), np.array([j.upper for j in joints])


def random_configurations(model, rng, count):
    lower, upper = joint_limits(model)
    for _ in range(count):
        xi = np.concatenate(
            [
                rng.uniform(-2.0, 2.0, 3),
                rng.uniform(-0.4, 0.4, 3) * np.array([1.0, 1.0, 5.0]),
                rng.uniform(lower + 0.4, upper - 0.4),
            ]
        )
        yield xi, float(rng.uniform(0.0, 30.0))


@pytest.fixture(scope="module")
def c1_plan(model):
    planner = build_hqp_planner(model, config("circle", "c1"))
    return planner, planner.run(duration=20.0)


# ----------------------------------------------------------------------------- closed form
@pytest.mark.parametrize("scenario", ["line", "circle"])
@pytest.mark.parametrize("variant", ["c2", "c1", "pinv"])
def test_closed_form_equivalent_settings_reproduce_the_closed_form_along_its_plan(
    model, scenario, variant
):
    # Q = diag(W) (symmetric; c1 needs Q diagonal), all hard constraints on but inactive.
    cfg = config(scenario, variant)
    metric = hqp_metric(cfg)
    settings = closed_form_equivalent() if variant != "pinv" else HQPSettings()
    hqp = build_hqp_planner(model, cfg, settings)
    closed = closed_form_twin(model, hqp, variant, metric)
    plan = closed.run()
    compared = 0
    for k in range(1, len(plan.time), 7):
        if not well_conditioned(model, plan.xi[k], hqp.index):
            continue
        conf = Configuration.of(model, plan.xi[k])
        result = hqp.solve(conf, plan.time[k], plan.zeta[k - 1])
        assert result.status == "optimal" and result.n_active == 0
        np.testing.assert_allclose(
            result.zeta, closed.velocity(conf, plan.time[k], plan.zeta[k - 1]), atol=1e-6
        )
        compared += 1
    assert compared > len(plan.time) // 10


@pytest.mark.parametrize("variant", ["c2", "c1"])
def test_closed_form_equivalence_on_random_configurations(model, rng, variant):
    # c2 with a full (non-diagonal) SPD metric; c1 needs W K_zeta symmetric: diagonal W.
    metric = spd_metric(rng) if variant == "c2" else np.diag(rng.uniform(0.05, 1.0, 9))
    settings = closed_form_equivalent(actuator=False, v_max=np.full(9, 1e4), joint_margin=0.0)
    # Small gains keep the targets of far-off configurations within the joint dampers.
    cfg = config("circle", variant, K_f=[0.1] * 6, K_s=0.1)
    hqp = build_hqp_planner(model, cfg, settings, metric=metric)
    closed = closed_form_twin(model, hqp, variant, metric)
    compared = 0
    for xi, t in random_configurations(model, rng, 60):
        if not well_conditioned(model, xi, hqp.index):
            continue
        conf = Configuration.of(model, xi)
        result = hqp.solve(conf, t)
        assert result.status == "optimal" and result.n_active == 0
        np.testing.assert_allclose(result.zeta, closed.velocity(conf, t), atol=1e-6, rtol=0)
        compared += 1
    assert compared >= 40


def test_task_form_is_not_the_closed_form_but_at_least_as_good_on_the_coordination(model, rng):
    # (41) projects J_s^+ v_s; the true hierarchy minimizes ‖J_s ζ − v_s‖ in the null space.
    cfg = config("line", "c2", K_f=[0.1] * 6, K_s=0.1)
    hqp = build_hqp_planner(model, cfg, HQPSettings(actuator=False, v_max=np.full(9, 1e4)))
    closed = closed_form_twin(model, hqp, "c2", hqp_metric(cfg))
    gaps = []
    for xi, t in random_configurations(model, rng, 20):
        conf = Configuration.of(model, xi)
        result = hqp.solve(conf, t)
        assert result.n_active == 0
        zeta_cf = closed.velocity(conf, t)
        j_s = hqp.secondary.compute_jacobian(conf)
        v_s = hqp.secondary.compute_target(conf, t, hqp.dt)
        np.testing.assert_allclose(
            result.residual("end_effector"),
            np.linalg.norm(conf.jacobian @ zeta_cf - hqp.primary.compute_target(conf, t, hqp.dt)),
            atol=1e-7,
        )
        gaps.append(np.linalg.norm(j_s @ zeta_cf - v_s) - result.residual("coordination"))
    assert min(gaps) > -1e-8
    assert max(gaps) > 1e-3


# ----------------------------------------------------------------------------- hierarchy
@pytest.mark.parametrize("perturbed_zeta_prev", [False, True])
def test_a_lower_level_never_changes_a_higher_optimum(model, rng, c1_plan, perturbed_zeta_prev):
    # With zeta_prev perturbed the actuator rows are active: the hierarchy must still hold.
    planner, plan = c1_plan
    active = 0
    for k in range(1, len(plan.time), 97):
        # Directions of J below the rank cut (next to q1 = 0) count as free, as in the
        # closed form's N: the hierarchy is exact for the cut problem; test away from it.
        if not well_conditioned(model, plan.xi[k], planner.index):
            continue
        zp = plan.zeta[k - 1] + (rng.normal(0.0, 0.05, 9) if perturbed_zeta_prev else 0.0)
        stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
        base = solve_stack(stack, planner.settings)
        assert base.status == "optimal"
        active += base.n_active > 0
        for _ in range(3):
            levels = list(stack.levels)
            for i in range(1, len(levels)):
                lv = levels[i]
                levels[i] = lv._replace(b=lv.b + rng.normal(0.0, 1.0, lv.b.shape))
            other = solve_stack(stack._replace(levels=tuple(levels)), planner.settings)
            top = stack.levels[0]
            np.testing.assert_allclose(top.A @ other.zeta[stack.coordinates],
                                       top.A @ base.zeta[stack.coordinates], atol=1e-8)  # fmt: skip
            assert other.levels[0].residual == pytest.approx(base.levels[0].residual, abs=1e-8)
    if perturbed_zeta_prev:
        assert active > 0


def test_each_level_is_optimal_on_the_optimal_set_above_cvxpy(model, rng, c1_plan):
    cp = pytest.importorskip("cvxpy")
    planner, plan = c1_plan
    k = 300
    zp = plan.zeta[k - 1] + rng.normal(0.0, 0.05, 9)  # active actuator rows
    stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
    result = solve_stack(stack, planner.settings)
    assert result.n_active > 0
    x = cp.Variable(stack.n)
    hard = [x >= stack.lb, x <= stack.ub, stack.G @ x <= stack.h]
    keep = []
    for i, level in enumerate(stack.levels[:2]):
        cost = cp.sum_squares(level.A @ x - level.b)
        cp.Problem(cp.Minimize(cost), hard + keep).solve(solver="CLARABEL")
        assert np.sqrt(cost.value) == pytest.approx(result.levels[i].residual, abs=1e-5)
        keep.append(level.A @ x == level.A @ x.value)  # the optimal set of this level


def test_the_built_level_qp_solved_by_cvxpy(model, rng, c1_plan):
    cp = pytest.importorskip("cvxpy")
    planner, plan = c1_plan
    k = 500
    zp = plan.zeta[k - 1] + rng.normal(0.0, 0.05, 9)
    stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
    first = build_level(stack, 0)
    assert isinstance(first, qpsolvers.Problem)
    x0 = solve(first, "daqp").x
    second = build_level(stack, 1, first.zeta(x0), first.next_basis)
    for problem in (first, second):
        n = problem.q.shape[0]
        z = cp.Variable(n)
        cons = [problem.G @ z <= problem.h] if problem.G is not None else []
        if problem.lb is not None:
            cons += [z >= problem.lb, z <= problem.ub]
        obj = 0.5 * cp.quad_form(z, cp.psd_wrap(problem.P)) + problem.q @ z
        cp.Problem(cp.Minimize(obj), cons).solve(solver="CLARABEL")
        np.testing.assert_allclose(solve(problem, "daqp").x, z.value, atol=1e-5)


# ----------------------------------------------------------------------------- backends
@pytest.mark.parametrize("backend", sorted(BACKEND_TOL))
@pytest.mark.parametrize("mode", ["strict", "weighted"])
def test_every_installed_backend_gives_the_same_velocity(model, rng, c1_plan, backend, mode):
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed")
    planner, plan = c1_plan
    reference = planner.settings.replace(mode=mode)  # daqp native, with the shortcut
    settings = reference.replace(backend=backend, native=False, shortcut=False)
    for k in (350, 600, 800):
        assert well_conditioned(model, plan.xi[k], planner.index)
        for noise in (0.0, 0.05):  # inactive, then active actuator rows
            zp = plan.zeta[k - 1] + rng.normal(0.0, noise, 9)
            stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
            ref = solve_stack(stack, reference)
            got = solve_stack(stack, settings)
            assert got.status == ref.status == "optimal"
            np.testing.assert_allclose(got.zeta, ref.zeta, atol=BACKEND_TOL[backend], rtol=0)


def test_daqp_native_and_through_qpsolvers_agree(model, rng, c1_plan):
    planner, plan = c1_plan
    for k in range(1, len(plan.time), 111):
        zp = plan.zeta[k - 1] + rng.normal(0.0, 0.05, 9)
        stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
        for problem in (build_level(stack, 0), build_weighted(stack)):
            native, via = solve_daqp(problem), solve(problem, "daqp")
            assert native.status == via.status == "optimal"
            np.testing.assert_allclose(native.x, via.x, atol=1e-10)
        a = solve_stack(stack, planner.settings.replace(shortcut=False))
        b = solve_stack(stack, planner.settings.replace(shortcut=False, native=False))
        np.testing.assert_allclose(a.zeta, b.zeta, atol=1e-10)


@pytest.mark.parametrize("mode", ["strict", "weighted"])
def test_the_unconstrained_shortcut_changes_nothing(model, rng, c1_plan, mode):
    # Where every level's unconstrained optimum is feasible the backend is not asked.
    planner, plan = c1_plan
    on = planner.settings.replace(mode=mode)
    off = on.replace(shortcut=False)
    for k in range(1, len(plan.time), 53):
        for noise in (0.0, 0.05):
            zp = plan.zeta[k - 1] + rng.normal(0.0, noise, 9)
            stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], zp)
            a, b = solve_stack(stack, on), solve_stack(stack, off)
            assert a.status == b.status == "optimal"
            assert [lv.rank for lv in a.levels] == [lv.rank for lv in b.levels]
            np.testing.assert_allclose(a.zeta, b.zeta, atol=1e-9)


# ----------------------------------------------------------------------------- hard constraints
def beyond_q2_limit(model):
    xi, _ = model.initial_state()
    xi[6] = 0.3
    xi[7] = joint_limits(model)[1][1] + 0.3  # 0.3 rad past q2's upper limit
    return Configuration.of(model, xi)


@pytest.mark.parametrize("mode", ["strict", "weighted"])
def test_contradictory_bounds_are_relaxed_and_reported(model, mode):
    # Past the limit the damper asks q̇2 ≤ −9.7 rad/s while |q̇2| ≤ 1 rad/s: lb > ub.
    planner = build_hqp_planner(model, config(), HQPSettings(mode=mode))
    stack = planner.build_stack(beyond_q2_limit(model), 1.0)
    assert np.any(stack.lb > stack.ub)
    result = solve_stack(stack, planner.settings)
    assert result.status == "relaxed"
    assert all(level.status == "relaxed" for level in result.levels)
    assert result.relaxation > 1.0
    assert {"q2_dot upper", "q2_dot lower"} <= set(result.relaxed)
    assert np.all(np.isfinite(result.zeta))


@pytest.mark.parametrize("mode", ["strict", "weighted"])
def test_an_infeasible_level_is_reported_not_raised(model, mode):
    planner = build_hqp_planner(model, config(), HQPSettings(mode=mode, relax=False))
    zeta, result = planner.step(beyond_q2_limit(model).xi, 1.0, np.zeros(9))
    assert result.status == "infeasible"
    assert not result.ok
    assert all(level.status == "infeasible" for level in result.levels)
    assert np.all(np.isfinite(zeta))


def test_actuator_infeasibility_from_the_disturbance_estimate_is_relaxed(model):
    planner = build_hqp_planner(model, config())
    xi, _ = model.initial_state()
    xi[6] = 0.3
    delta_hat = np.zeros(9)
    delta_hat[6:] = 1e3  # no joint velocity in ±1 rad/s makes up 1000 N·m in one period
    _, result = planner.step(xi, 1.0, np.zeros(9), delta_hat)
    assert result.status == "relaxed"
    assert any(row.startswith("tau_m") for row in result.relaxed)


def test_a_row_beyond_its_bound_at_rest_keeps_headroom(model):
    """A joint torque the disturbance estimate already pushes past its bound is widened to
    that holding torque plus holding_headroom (a fraction of the bound), so the plan keeps
    room to accelerate; the step reports the row."""
    for headroom in (0.0, 0.1):
        planner = build_hqp_planner(model, config(), HQPSettings(holding_headroom=headroom))
        xi, _ = model.initial_state()
        delta_hat = np.zeros(9)
        delta_hat[7] = -10.0  # joint 2: the holding torque is n − δ̂ ≈ 10 N·m > 3 N·m
        stack = planner.build_stack(Configuration.of(model, xi), 1.0, np.zeros(9), delta_hat)
        n_in = model.thrusters.n_inputs
        row = n_in - 2  # tau_m2 upper among [T1..T5, tau_m1..3] upper rows
        assert stack.row_labels[row] == "tau_m2 upper"
        at_rest = stack.G @ np.zeros(stack.n) - stack.h  # F(ζ_prev) − bound, scaled
        assert at_rest[row] == pytest.approx(-headroom, abs=1e-12)
        assert at_rest[0] < 0.0  # T1 upper: within its bound, not widened
        _, result = planner.step(xi, 1.0, np.zeros(9), delta_hat)
        assert "tau_m2 upper (holding)" in result.relaxed


def test_joint_limits_hold_when_active(model, rng):
    settings = HQPSettings(joint_gain=1.0, actuator=False, v_max=np.full(9, 1e3))
    planner = build_hqp_planner(model, config("circle", "c1"), settings)
    lower, upper = joint_limits(model)
    m = settings.joint_margin
    active = 0
    for xi, t in random_configurations(model, rng, 40):
        side = rng.integers(0, 2, 3).astype(bool)
        xi[6:] = np.where(side, upper - m - 1e-3, lower + m + 1e-3)
        result = planner.solve(Configuration.of(model, xi), t)
        assert result.status == "optimal"
        q_next = xi[6:] + planner.dt * result.zeta[6:]
        assert np.all(q_next <= upper - m + 1e-7)
        assert np.all(q_next >= lower + m - 1e-7)
        active += int(np.any(np.abs(q_next - (upper - m)) < 1e-8)
                      or np.any(np.abs(q_next - (lower + m)) < 1e-8))  # fmt: skip
    assert active > 10


def test_actuator_bounds_hold_when_active(model, rng, c1_plan):
    planner, plan = c1_plan
    th = model.thrusters
    limit = (1.0 - planner.settings.actuator_margin) * th.upper
    active = 0
    for k in range(1, len(plan.time), 37):
        xi, zp = plan.xi[k], plan.zeta[k - 1] + rng.normal(0.0, 0.1, 9)
        result = planner.solve(Configuration.of(model, xi), plan.time[k], zp)
        assert result.ok
        tau = (model.mass_matrix(xi) @ (result.zeta - zp) / planner.dt
               + model.bias_forces(xi, zp))  # fmt: skip
        f = th.B_pinv @ tau
        assert np.all(np.abs(f) <= limit + 1e-6)
        active += int(np.any(np.abs(f) > limit - 1e-6))
    assert active > 5


# ----------------------------------------------------------------------------- planner
@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_hqp_plan_follows_the_reference_with_per_step_status(model, scenario):
    planner = build_hqp_planner(model, config(scenario, "c1"))
    plan = planner.run()
    assert plan.ok, plan.message
    assert plan.variant == "hqp-strict"
    assert plan.error_position.max() < 1e-3
    assert np.degrees(plan.error_orientation.max()) < 0.1
    np.testing.assert_allclose(plan.zeta[:, 3], 0.0, atol=1e-12)
    n = len(plan.time)
    assert plan.statuses.shape == (n,) and set(plan.statuses) == {"optimal"}
    assert plan.residuals.shape == (n, 3)
    assert plan.level_names == ("end_effector", "coordination", "regularization")
    assert plan.residuals[:, 0].max() < 1e-6  # the end-effector task is met exactly
    cols = plan.columns()
    assert "hqp.residual.coordination" in cols and len({len(v) for v in cols.values()}) == 1
    assert plan.summary()["hqp_statuses"] == {"optimal": n}


def test_weighted_mode_approaches_the_strict_hierarchy(model, c1_plan):
    # Only with weights ≥ 1e4 apart: J's smallest singular value (~0.04 here) scales the
    # end-effector weight down by its square (docs/model.md §8).
    planner, plan = c1_plan
    k = 600
    conf, t, zp = Configuration.of(model, plan.xi[k]), plan.time[k], plan.zeta[k - 1]
    strict = planner.solve(conf, t, zp)
    gaps = []
    for base in (1e4, 1e5, 1e6):
        weighted = build_hqp_planner(model, config("circle", "c1"),
                                     HQPSettings(mode="weighted", weight_base=base))  # fmt: skip
        result = weighted.solve(conf, t, zp)
        assert [lv.status for lv in result.levels] == ["optimal"] * 3
        gaps.append(np.abs(result.zeta - strict.zeta).max())
    assert gaps[0] > 5.0 * gaps[1] > 25.0 * gaps[2]
    assert gaps[2] < 1e-4


def test_roll_task_equals_fixed_roll(model, c1_plan):
    planner, plan = c1_plan
    task = build_hqp_planner(model, config("circle", "c1"), HQPSettings(roll="task"))
    assert task.level_names[0] == "roll" and task.index.shape == (9,)
    for k in (50, 500, 900):
        conf, t, zp = Configuration.of(model, plan.xi[k]), plan.time[k], plan.zeta[k - 1]
        result = task.solve(conf, t, zp)
        assert result.residual("roll") < 1e-12
        np.testing.assert_allclose(result.zeta, planner.solve(conf, t, zp).zeta, atol=1e-8)


def test_online_step_plans_from_the_estimate_with_the_disturbance(model, c1_plan):
    planner, plan = c1_plan
    k = 200
    xi_hat = plan.xi[k] + np.r_[0.01, -0.01, 0.0, 0.0, 0.002, 0.0, 0.001, 0.0, 0.0]
    zeta, result = planner.step(xi_hat, plan.time[k], plan.zeta[k - 1])
    assert result.status == "optimal"
    np.testing.assert_array_equal(zeta, result.zeta)
    conf = Configuration.of(model, xi_hat)
    np.testing.assert_allclose(zeta, planner.solve(conf, plan.time[k], plan.zeta[k - 1]).zeta)
    # δ̂ enters the actuator rows: 2 N·m on joint 2 leaves it ±0.7 N·m to move with.
    delta = np.zeros(9)
    delta[7] = 2.0
    _, loaded = planner.step(xi_hat, plan.time[k], plan.zeta[k - 1], delta)
    assert loaded.ok and np.abs(loaded.zeta - zeta).max() > 1e-3
    with pytest.raises(uvms_opt.DimensionError):
        planner.step(xi_hat[:8], 0.0)


# ----------------------------------------------------------------------------- energy
def test_effort_term_lowers_the_predicted_effort(model, rng, c1_plan):
    planner, plan = c1_plan
    cfg = config("circle", "c1")
    weighted = build_hqp_planner(model, cfg, HQPSettings(mode="weighted"))
    with_term = build_hqp_planner(model, cfg, HQPSettings(mode="weighted", effort_weight=1.0))
    lexico = build_hqp_planner(model, cfg, HQPSettings(effort_level=1))
    assert lexico.level_names == ("end_effector", "effort", "coordination", "regularization")
    th = model.thrusters

    def predicted_effort(xi, zeta, zp):
        tau = model.mass_matrix(xi) @ (zeta - zp) / planner.dt + model.bias_forces(xi, zp)
        return float(np.sum((th.B_pinv @ tau / th.upper) ** 2))

    for k in (100, 600):
        xi, t, zp = plan.xi[k], plan.time[k], plan.zeta[k - 1] + rng.normal(0.0, 0.01, 9)
        conf = Configuration.of(model, xi)
        e_weighted = predicted_effort(xi, weighted.solve(conf, t, zp).zeta, zp)
        e_term = predicted_effort(xi, with_term.solve(conf, t, zp).zeta, zp)
        assert e_term < e_weighted
        # As a level right below the end-effector task: the least effort that meets it.
        result = lexico.solve(conf, t, zp)
        e_lexico = predicted_effort(xi, result.zeta, zp)
        assert e_lexico < predicted_effort(xi, planner.solve(conf, t, zp).zeta, zp)
        assert result.residual("end_effector") < 1e-6
        assert result.residual("effort") ** 2 == pytest.approx(e_lexico, rel=1e-9)


def test_effort_gradient_task_descends_the_static_effort(model, c1_plan):
    planner, plan = c1_plan
    grad = build_hqp_planner(model, config("circle", "c1"),
                             HQPSettings(gradient_level=1, gradient_gain=1.0))  # fmt: skip
    for k in (300, 900):
        xi, t, zp = plan.xi[k], plan.time[k], plan.zeta[k - 1]
        conf = Configuration.of(model, xi)

        def rate(zeta, xi=xi):
            h = 1e-4
            x1 = uvms_opt.planning.planner.integrate_configuration(xi, zeta, h)
            return (grad.static_effort(x1) - grad.static_effort(xi)) / h

        with_grad = grad.solve(conf, t, zp)
        assert with_grad.residual("end_effector") < 1e-6
        assert rate(with_grad.zeta) < rate(planner.solve(conf, t, zp).zeta)


PAYLOAD = np.array([0.0, 0.0, 9.81])  # 1 kg net in water at the end-effector, NED [N]


def test_payload_force_is_recovered_from_the_joint_rows(model, rng):
    hold = build_hqp_planner(model, config(), HQPSettings(holding_level=1))
    for _ in range(5):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.2, 9)
        delta = model.jacobian(xi)[:3].T @ PAYLOAD
        np.testing.assert_allclose(hold.payload_force(xi, delta), PAYLOAD, atol=1e-9)
        # the holding force: the restoring forces less the payload's, through B⁺
        tau = model.restoring_forces(xi) - delta
        np.testing.assert_allclose(
            hold.holding_force(xi, PAYLOAD), model.thrusters.B_pinv @ tau, atol=1e-9
        )


def test_holding_task_lowers_the_holding_force_on_the_path_within_the_pitch_limit(model):
    """Planned from the disturbance a payload makes, the holding level moves the
    vehicle and the arm, in the end-effector task's null space, to where the payload
    and the restoring moments cost less thrust; the pitch stays within its limit."""
    from uvms_opt.planning.planner import integrate_configuration

    limit = 0.1
    settings = HQPSettings(
        holding_level=1, pitch_limit=limit, holding_time=2.0, holding_damping=0.1
    )
    hold = build_hqp_planner(model, config(), settings)
    assert hold.level_names == ("end_effector", "holding", "coordination", "regularization")
    xi = model.initial_state()[0]
    zeta = np.zeros(9)

    weights = np.r_[np.ones(5), np.full(3, settings.holding_joint_weight)]

    def holding_norm(x):  # what the level minimizes: the weighted holding force
        return np.linalg.norm(weights * hold.holding_force(x, PAYLOAD))

    start = holding_norm(xi)
    for k in range(300):  # 6 s
        t = k * hold.dt
        zeta, result = hold.step(xi, t, zeta, model.jacobian(xi)[:3].T @ PAYLOAD)
        assert result.status == "optimal"
        xi = integrate_configuration(xi, zeta, hold.dt)
        p_ref = hold.trajectory.evaluate(t + hold.dt).position
        assert np.linalg.norm(model.forward_kinematics(xi)[:3, 3] - p_ref) < 1e-3
        assert abs(xi[4]) <= limit + 1e-9
    assert holding_norm(xi) < 0.6 * start
    # without the holding level the coordination plan keeps the holding force
    plain = build_hqp_planner(model, config())
    x2, z2 = model.initial_state()[0], np.zeros(9)
    for k in range(300):
        z2, _ = plain.step(x2, k * plain.dt, z2, model.jacobian(x2)[:3].T @ PAYLOAD)
        x2 = integrate_configuration(x2, z2, plain.dt)
    assert holding_norm(x2) > 0.95 * start


def test_pitch_limit_from_outside_only_forbids_moving_further_out(model):
    """An estimate can start beyond the limit: the plan may not pitch further out, and it
    is not asked to come back faster than it can (no contradictory bounds, no relaxation)."""
    limit = 0.1
    hqp = build_hqp_planner(model, config(), HQPSettings(pitch_limit=limit))
    k = int(np.flatnonzero(hqp.index == 4)[0])
    for theta in (0.12, 0.2, -0.2):
        xi = model.initial_state()[0]
        xi[4] = theta
        stack = hqp.build_stack(Configuration.of(model, xi), 1.0)
        lb, ub = stack.lb[k], stack.ub[k]
        assert lb <= ub
        assert (ub <= 0.0) if theta > 0 else (lb >= 0.0)
        result = hqp.solve(Configuration.of(model, xi), 1.0)
        assert result.status == "optimal", result.relaxed
        assert np.sign(result.zeta[4]) != np.sign(theta) or result.zeta[4] == 0.0
    inside = model.initial_state()[0]
    inside[4] = 0.095  # inside, near the limit: the damper binds before the velocity bound
    stack = hqp.build_stack(Configuration.of(model, inside), 1.0)
    assert stack.ub[k] == pytest.approx(hqp.settings.joint_gain * 0.005 / hqp.dt)


def test_holding_anchor_rows_are_the_heading_and_the_swing(model):
    from uvms_opt.planning.tasks.holding import LATERAL_ROWS as _LATERAL_ROWS

    xi = model.initial_state()[0]
    j_s = model.task_jacobian(xi, 2)  # η_s = [φ, θ, ψ, q1, q2]
    np.testing.assert_array_equal(j_s[list(_LATERAL_ROWS)], np.eye(9)[[5, 6]])  # r, q̇1


# ----------------------------------------------------------------------------- settings
def test_settings_and_metric_are_validated(model):
    with pytest.raises(uvms_opt.ParameterError, match=r"hqp\.mode"):
        HQPSettings(mode="lexicographic")
    with pytest.raises(uvms_opt.ParameterError, match=r"hqp\.roll"):
        HQPSettings(roll="free")
    with pytest.raises(uvms_opt.exceptions.SolverNotAvailable, match="installed"):
        HQPSettings(backend="no-such-solver")
    with pytest.raises(uvms_opt.ParameterError, match=r"hqp\.joint_gain"):
        HQPSettings(joint_gain=0.0)
    for name, value in (("holding_time", 0.0), ("pitch_limit", 2.0), ("holding_level", -1),
                        ("holding_headroom", 1.5),
                        ("holding_damping", -1.0), ("holding_joint_weight", 0.0)):  # fmt: skip
        with pytest.raises(uvms_opt.ParameterError, match=rf"hqp\.{name}"):
            HQPSettings(**{name: value})
    for name, value in (("holding_level", 1.5), ("holding_level", True), ("effort_level", "1"),
                        ("holding_anchor", "a"), ("pitch_limit", True)):  # fmt: skip
        with pytest.raises(uvms_opt.ParameterError, match=rf"^hqp\.{name}: "):
            HQPSettings(**{name: value})
    from uvms_opt.planning.hqp import settings_from_table

    with pytest.raises(uvms_opt.ParameterError, match=r"^planner\.hqp\.holding_time: "):
        settings_from_table({"holding_time": 0.0})
    from uvms_opt.planning import paper_motion_distribution

    with pytest.raises(uvms_opt.ParameterError, match="symmetric"):
        build_hqp_planner(model, config(), metric=paper_motion_distribution())
    with pytest.raises(uvms_opt.ParameterError, match="static-roll"):
        build_hqp_planner(model, config(roll="static"), HQPSettings(roll="task"))
    w = paper_motion_distribution()
    np.testing.assert_array_equal(hqp_metric(config()), np.diag(np.diag(w)))
    np.testing.assert_array_equal(hqp_metric(config(variant="pinv")), np.eye(9))


def test_level_problems_are_qpsolvers_problems(model, c1_plan):
    planner, plan = c1_plan
    k = 500
    stack = planner.build_stack(Configuration.of(model, plan.xi[k]), plan.time[k], plan.zeta[k - 1])
    first = build_level(stack, 0)
    assert isinstance(first, LevelProblem) and isinstance(first, qpsolvers.Problem)
    assert first.rank == 6 and first.next_basis.shape == (8, 2)
    np.testing.assert_allclose(first.next_basis.T @ first.next_basis, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(stack.levels[0].A @ first.next_basis, 0.0, atol=1e-10)


def test_static_roll_placement_works_with_the_hqp(model):
    from uvms_opt.planning.roll import StaticRoll

    plan = build_hqp_planner(model, config("line", "c1", roll="static")).run()
    assert plan.ok
    assert np.degrees(plan.xi[-1, 3]) < -0.9  # the arm swung out: the vehicle rolls
    assert abs(StaticRoll(model).moment(plan.xi[-1])) < 1e-6
    assert plan.error_position.max() < 1e-3
