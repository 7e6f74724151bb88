"""Task objects (planning/tasks): the QP-objective contract, the step context, each task."""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.planning import PlannerConfig, hqp_metric, load_scenario
from uvms_opt.planning.hqp import build_hqp_planner
from uvms_opt.planning.planner import build_tasks
from uvms_opt.planning.tasks import (
    ClosedFormCoordinationTask,
    EffortGradientTask,
    EffortTask,
    HoldingTask,
    Objective,
    QPTask,
    RegularizationTask,
    RollTask,
    StepContext,
    default_metric,
)


def tasks(model, variant="c1", scenario="line"):
    return build_tasks(model, PlannerConfig.from_scenario(load_scenario(scenario), variant=variant))


def random_step(model, rng, **kw):
    xi = model.initial_state()[0] + rng.normal(0.0, 0.2, 9)
    return StepContext.of(model, xi, float(rng.uniform(0.0, 30.0)), 0.02,
                          rng.normal(0.0, 0.1, 9), rng.normal(0.0, 1.0, 9), **kw)  # fmt: skip


def test_the_default_objective_is_the_jacobian_and_the_target(model, rng):
    t = tasks(model)
    for _ in range(5):
        step = random_step(model, rng)
        for task in (t.primary, t.secondary):
            obj = task.compute_qp_objective(step)
            assert isinstance(obj, Objective) and not obj.on_variables
            np.testing.assert_array_equal(obj.A, task.compute_jacobian(step.conf))
            np.testing.assert_array_equal(obj.b, task.compute_target(step.conf, step.t, step.dt))


def test_a_task_weight_is_validated_where_it_is_set(model):
    t = tasks(model)
    for bad in (-1.0, 0.0, float("nan"), np.inf, "x", np.ones((2, 2)), []):
        with pytest.raises(uvms_opt.ParameterError, match=r"^end_effector\.weight: expected"):
            t.primary.set_weight(bad)
        with pytest.raises(uvms_opt.ParameterError, match=r"^end_effector\.weight: expected"):
            t.primary.weight = bad
    t.primary.weight = 2
    assert t.primary.weight == 2.0 and isinstance(t.primary.weight, float)
    t.primary.set_weight([1.0, 2.0])
    assert isinstance(t.primary.weight, np.ndarray) and not t.primary.weight.flags.writeable
    t.primary.weight = None
    assert t.primary.weight is None


def test_objectives_are_unweighted_and_the_stack_weighs_every_task_once(model, rng):
    """Shipped and user tasks alike: level rows = diag(w) (A, b) of the unweighted objective."""
    from uvms_opt.planning import HierarchicalPlanner
    from uvms_opt.planning.tasks import Configuration

    shipped = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("line")))
    (ee,), (coord,), (reg,) = shipped.levels
    a_mine, b_mine = rng.normal(size=(2, 9)), rng.normal(size=2)
    mine = _Fixed("mine", a_mine, b_mine)
    planner = HierarchicalPlanner(model, [[ee], [coord, mine], [reg]], shipped.limits)
    conf = Configuration.of(model, model.initial_state()[0] + rng.normal(0.0, 0.05, 9))
    v = planner.index
    plain = planner.build_stack(conf, 1.0)
    step = planner.step_context(conf, 1.0)
    np.testing.assert_array_equal(ee.compute_qp_objective(step).A[:, v], plain.levels[0].A)
    w_ee, w_mine, w_reg = np.arange(1.0, 7.0), 10.0, 3.0
    try:
        ee.set_weight(w_ee)
        mine.weight = w_mine
        reg.set_weight(w_reg)
        obj = ee.compute_qp_objective(planner.step_context(conf, 1.0))
        np.testing.assert_array_equal(obj.A[:, v], plain.levels[0].A)  # unweighted
        stack = planner.build_stack(conf, 1.0)
    finally:
        ee.set_weight(None)
        reg.set_weight(None)
    np.testing.assert_array_equal(stack.levels[0].A, w_ee[:, None] * plain.levels[0].A)
    np.testing.assert_array_equal(stack.levels[0].b, w_ee * plain.levels[0].b)
    np.testing.assert_array_equal(stack.levels[1].A[:5], plain.levels[1].A[:5])
    np.testing.assert_array_equal(stack.levels[1].A[5:], w_mine * a_mine[:, v])
    np.testing.assert_array_equal(stack.levels[1].b[5:], w_mine * b_mine)
    np.testing.assert_array_equal(stack.levels[2].A, w_reg * plain.levels[2].A)
    mine.weight = np.ones(3)  # k = 2 rows
    with pytest.raises(uvms_opt.DimensionError,
                       match=r"^levels\[1\]\[1\] \(_Fixed\)\.weight: expected shape \(2,\)"):
        planner.build_stack(conf, 1.0)


def test_a_weight_changes_the_plan_of_a_user_task(model):
    """Two user tasks pull u to ±0.05 m/s at the top: the weight decides between them.

    Without limits the top level is a plain least squares: u = (0.05 − w² 0.05) / (1 + w²).
    """
    from uvms_opt.planning import HierarchicalPlanner

    shipped = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("line")))
    a = np.zeros((1, 9))
    a[0, 0] = 1.0
    for w, u in ((None, 0.0), (1.0, 0.0), (4.0, (0.05 - 16.0 * 0.05) / 17.0)):
        pull, push = _Fixed("pull", a, np.array([0.05])), _Fixed("push", a, np.array([-0.05]))
        push.weight = w
        planner = HierarchicalPlanner(model, [[pull, push], *shipped.levels])
        plan = planner.run(duration=0.2)
        np.testing.assert_allclose(plan.zeta[1:, 0], u, atol=1e-12)
    bad = type("Bad", (QPTask,), {"name": "bad", "weight": float("nan"),
                                  "compute_qp_objective": lambda self, s: Objective(a, a[0, :1])})
    with pytest.raises(uvms_opt.ParameterError, match=r"^levels\[1\]\[0\] \(Bad\)\.weight"):
        HierarchicalPlanner(model, [shipped.levels[0], [bad()]])


def test_the_step_computes_dynamics_once_and_the_force_map_is_the_allocated_force(model, rng):
    for _ in range(5):
        step = random_step(model, rng)
        assert not step.has_forces
        assert step.mass_matrix is step.mass_matrix and step.bias_forces is step.bias_forces
        f = step.forces()
        assert step.forces() is f
        v = step.variables
        th = model.thrusters
        half = 0.5 * (th.upper - th.lower)
        zeta = np.zeros(9)
        zeta[v] = rng.normal(0.0, 0.3, v.shape[0])
        tau = (
            step.mass_matrix @ (zeta - step.zeta_prev) / step.dt + step.bias_forces - step.delta_hat
        )
        np.testing.assert_allclose(f.E @ zeta[v] + f.e, th.B_pinv @ tau / half, atol=1e-9)
        held = th.B_pinv @ (step.bias_forces - step.delta_hat) / half
        np.testing.assert_allclose(f.hold, held, atol=1e-12)


def test_regularization_rows_are_the_metric_and_the_damping(model, rng):
    t = tasks(model, "c1")
    q = hqp_metric(PlannerConfig.from_scenario(load_scenario("line")))
    reg = RegularizationTask(q, t.self_motion)
    plain = RegularizationTask(q)
    np.testing.assert_array_equal(RegularizationTask().metric.metric, default_metric())
    np.testing.assert_array_equal(default_metric(), q)  # the same default both routes use
    for _ in range(5):
        step = random_step(model, rng)
        v = step.variables
        z = rng.normal(size=v.shape[0])
        alpha = float(t.self_motion.schedule(step.t))
        k = t.self_motion.K_zeta[v]
        q_v = q[np.ix_(v, v)]
        obj = reg.compute_qp_objective(step)
        assert obj.on_variables and np.all(obj.b == 0.0)
        expected = z @ q_v @ z + alpha * (np.sqrt(k) * z) @ q_v @ (np.sqrt(k) * z)
        assert np.sum((obj.A @ z) ** 2) == pytest.approx(expected, rel=1e-12)
        assert np.sum((plain.compute_qp_objective(step).A @ z) ** 2) == pytest.approx(
            z @ q_v @ z, rel=1e-12
        )


def test_the_metric_is_validated():
    with pytest.raises(uvms_opt.ParameterError, match="symmetric"):
        RegularizationTask(np.triu(np.ones((9, 9))))
    with pytest.raises(uvms_opt.ParameterError, match="positive definite"):
        RegularizationTask(-np.eye(9))
    with pytest.raises(uvms_opt.ParameterError, match="square"):
        RegularizationTask(np.ones((9, 8)))
    with pytest.raises(uvms_opt.ParameterError, match="effort_weight"):
        RegularizationTask(effort_weight=-1.0)


def test_the_closed_form_coordination_rows_are_the_distance_to_the_projected_target(model, rng):
    t = tasks(model, "c2")
    cf = ClosedFormCoordinationTask(t.secondary)
    q = default_metric()
    for _ in range(5):
        step = random_step(model, rng)
        v = step.variables
        obj = cf.compute_qp_objective(step)
        j_s = t.secondary.compute_jacobian(step.conf)[:, v]
        v_s = t.secondary.compute_target(step.conf, step.t, step.dt)
        zeta_s = np.linalg.pinv(j_s, rcond=1e-10) @ v_s
        z = rng.normal(size=v.shape[0])
        r = obj.A @ z - obj.b
        d = z - zeta_s
        assert r @ r == pytest.approx(d @ q[np.ix_(v, v)] @ d, rel=1e-10)


def test_effort_residual_is_the_predicted_effort(model, rng):
    step = random_step(model, rng)
    obj = EffortTask().compute_qp_objective(step)
    f = step.forces()
    v = step.variables
    z = rng.normal(0.0, 0.2, v.shape[0])
    assert obj.on_variables
    np.testing.assert_allclose(obj.A @ z - obj.b, f.E @ z + f.e, rtol=1e-14)


def test_effort_gradient_target_descends_the_static_effort(model, rng):
    task = EffortGradientTask(model, gain=1.0)
    for _ in range(5):
        step = random_step(model, rng)
        obj = task.compute_qp_objective(step)
        np.testing.assert_array_equal(obj.A, np.eye(step.variables.shape[0]))
        zeta = np.zeros(9)
        zeta[step.variables] = 1e-3 * obj.b
        x1 = uvms_opt.planning.planner.integrate_configuration(step.xi, zeta, 1.0)
        assert task.static_effort(x1, step.delta_hat) < task.static_effort(step.xi, step.delta_hat)
    with pytest.raises(uvms_opt.ParameterError, match="gradient_gain"):
        EffortGradientTask(model, gain=-1.0)


def test_holding_force_rate_is_shared_once_per_step_and_is_the_force_derivative(model, rng):
    t = tasks(model, "c1")
    hold = HoldingTask(model, anchor=t.secondary)
    payload = np.array([0.0, 0.0, 9.81])
    for _ in range(3):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.2, 9)
        delta = model.jacobian(xi)[:3].T @ payload
        step = StepContext.of(model, xi, 1.0, 0.02, np.zeros(9), delta)
        a, b = hold.force_rate(step)
        assert hold.force_rate(step)[0] is a
        zeta = np.zeros(9)
        zeta[step.variables] = rng.normal(0.0, 0.1, 8)
        h = 1e-5
        x1 = uvms_opt.planning.planner.integrate_configuration(xi, zeta, h)
        f_E = hold.payload_force(xi, delta)
        rest = delta - model.jacobian(xi)[:3].T @ f_E
        rate = (hold.holding_force(x1, f_E, rest) - hold.holding_force(xi, f_E, rest)) / h
        np.testing.assert_allclose(a @ zeta, rate, rtol=1e-3, atol=1e-4)
        np.testing.assert_allclose(b, -hold.holding_force(xi, f_E, rest) / hold.time, rtol=1e-12)
        obj = hold.compute_qp_objective(step)
        assert obj.A.shape == (8 + 2 + 8, 8)  # weighted rows, the ψ/q1 anchor, the damping
    with pytest.raises(uvms_opt.ParameterError, match="holding_time"):
        HoldingTask(model, time=0.0)


def test_roll_task_is_the_roll_rate(model, rng):
    step = random_step(model, rng)
    obj = RollTask().compute_qp_objective(step)
    z = rng.normal(size=9)
    assert obj.A @ z == pytest.approx([z[3]]) and np.all(obj.b == 0.0)


def test_self_motion_objective_is_half_alpha_zeta_k_zeta(model, rng):
    sm = tasks(model, "c1").self_motion
    step = random_step(model, rng)
    obj = sm.compute_qp_objective(step)
    z = rng.normal(size=9)
    alpha = float(sm.schedule(step.t))
    assert np.sum((obj.A @ z) ** 2) == pytest.approx(alpha * z @ (sm.K_zeta * z), rel=1e-12)


class _Fixed(QPTask):
    """A task of one's own: fixed rows over ζ."""

    def __init__(self, name, A, b):
        self.name, self.A, self.b = name, A, b

    def compute_qp_objective(self, step):
        return Objective(self.A, self.b)


def test_tasks_of_one_level_stack_their_rows(model, rng):
    from uvms_opt.planning import HierarchicalPlanner
    from uvms_opt.planning.tasks import Configuration

    shipped = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("line"),
                                                                   variant="c2"))  # fmt: skip
    ee, coord, reg = shipped.levels
    a, b = rng.normal(size=(2, 9)), rng.normal(size=2)
    extra = _Fixed("extra", a, b)
    planner = HierarchicalPlanner(model, [ee, [coord[0], extra], reg], shipped.limits)
    assert planner.level_names == ("end_effector", "coordination+extra", "regularization")
    conf = Configuration.of(model, model.initial_state()[0])
    stack = planner.build_stack(conf, 1.0)
    level = stack.levels[1]
    v = planner.index
    np.testing.assert_array_equal(level.A[5:], a[:, v])
    np.testing.assert_array_equal(level.b[5:], b)
    np.testing.assert_array_equal(level.A[:5], coord[0].compute_jacobian(conf)[:, v])
    with pytest.raises(uvms_opt.DimensionError,
                       match=r"^levels\[1\]\[0\] \(_Fixed\)\.compute_qp_objective\(\)\.A "):
        bad = _Fixed("extra", np.ones((2, 4)), b)
        HierarchicalPlanner(model, [ee, [bad], reg]).build_stack(conf, 1.0)
