"""Limit objects (planning/limits) and how the planner stacks them; the planner's validation."""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.planning import (
    ActuatorLimit,
    Constraint,
    DepthLimit,
    HierarchicalPlanner,
    JointLimit,
    Limit,
    PitchLimit,
    PlannerConfig,
    VelocityLimit,
    load_scenario,
)
from uvms_opt.planning.hqp import HQPSettings, SolverSettings, build_hqp_planner, solve_stack
from uvms_opt.planning.roll import StaticRoll
from uvms_opt.planning.tasks import Configuration, HoldingTask, StepContext


def c2(model, **settings):
    cfg = PlannerConfig.from_scenario(load_scenario("line"), variant="c2")
    return build_hqp_planner(model, cfg, HQPSettings(**settings) if settings else None)


def step_at(model, xi, zeta_prev=None, delta_hat=None):
    return StepContext.of(model, xi, 1.0, 0.02, zeta_prev, delta_hat)


def test_velocity_limit_is_a_box_and_is_validated(model):
    v = np.arange(1.0, 10.0)
    c = VelocityLimit(v).compute_qp_inequalities(step_at(model, model.initial_state()[0]))
    np.testing.assert_array_equal(c.ub, v)
    np.testing.assert_array_equal(c.lb, -v)
    assert c.G is None
    with pytest.raises(uvms_opt.ParameterError, match="v_max"):
        VelocityLimit([1.0, 0.0])
    with pytest.raises(uvms_opt.DimensionError, match="v_max"):
        VelocityLimit(np.ones(8)).compute_qp_inequalities(step_at(model, model.initial_state()[0]))


def test_joint_damper_lands_on_the_margin_with_unit_gain(model, rng):
    limit = JointLimit(model, margin=0.05, gain=1.0)
    for _ in range(10):
        xi = model.initial_state()[0]
        xi[6:] = rng.uniform(limit.q_lower + 0.1, limit.q_upper - 0.1)
        c = limit.compute_qp_inequalities(step_at(model, xi))
        assert np.all(np.isinf(c.ub[:6])) and np.all(np.isinf(c.lb[:6]))
        np.testing.assert_allclose(xi[6:] + 0.02 * c.ub[6:], limit.q_upper - 0.05, atol=1e-12)
        np.testing.assert_allclose(xi[6:] + 0.02 * c.lb[6:], limit.q_lower + 0.05, atol=1e-12)
    with pytest.raises(uvms_opt.ParameterError, match="joint_gain"):
        JointLimit(model, gain=1.5)


def test_pitch_limit_never_contradicts_itself(model):
    limit = PitchLimit(0.1, gain=0.5)
    for theta in (-0.3, -0.1, 0.0, 0.05, 0.1, 0.3):
        xi = model.initial_state()[0]
        xi[4] = theta
        c = limit.compute_qp_inequalities(step_at(model, xi))
        assert c.lb[4] <= 0.0 <= c.ub[4]
        assert np.all(np.isinf(np.delete(c.ub, 4)))
        if abs(theta) < 0.1:
            assert c.ub[4] == pytest.approx(0.5 * (0.1 - theta) / 0.02)


def test_actuator_rows_keep_the_allocated_force_within_the_margin(model, rng):
    limit = ActuatorLimit(model, margin=0.2)
    th = model.thrusters
    assert limit.labels[0] == "T1 upper" and limit.labels[-1] == "tau_m3 lower"
    for _ in range(10):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.05, 9)
        step = step_at(model, xi, rng.normal(0.0, 0.02, 9))
        c = limit.compute_qp_inequalities(step)
        assert c.on_variables and c.G.shape == (16, 8) and not c.widened
        zeta = np.zeros(9)
        zeta[step.variables] = rng.normal(0.0, 0.05, 8)
        tau = model.mass_matrix(xi) @ (zeta - step.zeta_prev) / 0.02 + model.bias_forces(
            xi, step.zeta_prev
        )
        f = th.B_pinv @ tau
        inside = np.all(np.abs(f) <= 0.8 * th.upper)
        assert inside == bool(np.all(c.G @ zeta[step.variables] <= c.h))


def test_actuator_rows_carry_the_holding_force_change(model, rng):
    hold = HoldingTask(model)
    plain, coupled = ActuatorLimit(model), ActuatorLimit(model, holding=hold)
    xi = model.initial_state()[0] + rng.normal(0.0, 0.1, 9)
    step = step_at(model, xi)
    a = coupled.compute_qp_inequalities(step).G
    b = plain.compute_qp_inequalities(step).G
    half = 0.5 * (model.thrusters.upper - model.thrusters.lower)
    d = (0.02 / half)[:, None] * hold.force_rate(step)[0][:, step.variables]
    np.testing.assert_allclose(a - b, np.concatenate((d, -d)), atol=1e-15)


def test_a_row_beyond_its_bound_is_widened_and_reported(model):
    xi = model.initial_state()[0]
    delta = np.zeros(9)
    delta[7] = -10.0  # joint 2's holding torque ≈ 10 N·m > 3 N·m
    c = ActuatorLimit(model, headroom=0.2).compute_qp_inequalities(step_at(model, xi, None, delta))
    assert c.widened == ("tau_m2 upper (holding)",)
    row = c.labels.index("tau_m2 upper")
    assert (c.G @ np.zeros(8) - c.h)[row] == pytest.approx(-0.2, abs=1e-12)


def test_depth_limit_rows_bound_the_depth_rate(model, rng):
    limit = DepthLimit(-1.0, 0.5, gain=1.0)
    for _ in range(10):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.3, 9)
        xi[2] = rng.uniform(-0.9, 0.4)
        c = limit.compute_qp_inequalities(step_at(model, xi))
        zeta = rng.normal(0.0, 1.0, 9)
        z_rate = np.linalg.solve(model.state_transform(xi), zeta)[2]  # ż of ξ̇ = J_ξ⁻¹ ζ
        np.testing.assert_allclose(c.G @ zeta, [z_rate, -z_rate], atol=1e-12)
        np.testing.assert_allclose(c.h, [(0.5 - xi[2]) / 0.02, (xi[2] + 1.0) / 0.02])
    with pytest.raises(uvms_opt.ParameterError, match="z_max"):
        DepthLimit(1.0, 0.0)


class _Band(Limit):
    """Rows over the whole ζ, no labels: the planner names and selects them."""

    name = "band"

    def compute_qp_inequalities(self, step):
        G = np.zeros((2, step.size))
        G[0, 6], G[1, 6] = 1.0, -1.0  # q̇1 ≤ −0.5 and −q̇1 ≤ −0.5: contradictory
        return Constraint(G=G, h=np.array([-0.5, -0.5]))


def test_rows_of_several_limits_stack_and_a_contradiction_is_relaxed_by_name(model):
    shipped = c2(model)
    planner = HierarchicalPlanner(model, shipped.levels, [*shipped.limits, _Band()], shipped.solver)
    conf = Configuration.of(model, model.initial_state()[0])
    stack = planner.build_stack(conf, 1.0)
    assert stack.row_labels[-2:] == ("band 0", "band 1") and stack.G.shape == (18, 8)
    assert stack.G.flags.c_contiguous
    np.testing.assert_array_equal(stack.G[-2:, 5], [1.0, -1.0])  # q̇1 is variable 5 of 8
    result = planner.solve(conf, 1.0)
    assert result.status == "relaxed" and {"band 0", "band 1"} & set(result.relaxed)


def test_the_planner_checks_what_it_is_given(model):
    shipped = c2(model)
    ee, coord, reg = shipped.levels
    with pytest.raises(uvms_opt.ParameterError, match=r"levels\[1\]"):
        HierarchicalPlanner(model, [ee, ["not a task"]])
    with pytest.raises(uvms_opt.ParameterError, match="EndEffectorTask"):
        HierarchicalPlanner(model, [coord, reg])
    with pytest.raises(uvms_opt.ParameterError, match="differ"):
        HierarchicalPlanner(model, [ee, coord, coord])
    with pytest.raises(uvms_opt.ParameterError, match=r"limits\[0\]"):
        HierarchicalPlanner(model, [ee], ["velocity"])
    with pytest.raises(uvms_opt.ParameterError, match="variables"):
        HierarchicalPlanner(model, [ee], variables=[3, 2])
    with pytest.raises(uvms_opt.ParameterError, match="static-roll"):
        HierarchicalPlanner(model, [ee], roll=StaticRoll(model), variables=np.ones(9, bool))
    with pytest.raises(uvms_opt.ParameterError, match=r"solver\.rcond"):
        SolverSettings(rcond=2.0)
    planner = HierarchicalPlanner(model, [ee, coord, reg], shipped.limits)
    assert planner.settings is None and planner.solver == SolverSettings()
    assert planner.variant == "hqp-strict"


def test_objects_and_settings_build_the_same_planner(model, rng):
    """The shipped stack rebuilt by hand from its objects plans the same ζ (bit for bit)."""
    shipped = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("circle")))
    by_hand = HierarchicalPlanner(model, shipped.levels, shipped.limits, SolverSettings())
    for _ in range(5):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.05, 9)
        zp = rng.normal(0.0, 0.05, 9)
        a, _ = shipped.step(xi, 2.0, zp)
        b, _ = by_hand.step(xi, 2.0, zp)
        np.testing.assert_array_equal(a, b)


def test_an_observer_sees_every_problem_and_changes_nothing(model, rng):
    planner = build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("line")))
    conf = Configuration.of(model, model.initial_state()[0] + rng.normal(0.0, 0.05, 9))
    stack = planner.build_stack(conf, 3.0, rng.normal(0.0, 0.05, 9))
    seen = []
    a = solve_stack(stack, planner.solver)
    b = solve_stack(stack, planner.solver, observer=lambda p, origin: seen.append(origin))
    np.testing.assert_array_equal(a.zeta, b.zeta)
    assert seen[0] == "hqp level 0" and "hqp level 1" in seen
