"""The joint-torque margin, the plan at rest at its end and the declared current.

The ``[planner.trajopt]`` keys ``joint_torque_margin``, ``final_rest`` and
``declared_current`` (docs/trajopt.md, "The joint-torque margin and the plan's end").

Short horizons only (the 4 s line of 0.6 m of tests/test_trajopt.py), a few
seconds of one core each.
"""

from __future__ import annotations

import numpy as np
import pytest

from uvms_opt.exceptions import ParameterError
from uvms_opt.planning.trajopt import TrajoptSettings, build_trajopt_planner
from uvms_opt.sim import load, nominal_model

SHORT = {"trajectory": {"accel_time": 1.0, "cruise_time": 2.0, "decel_time": 1.0, "length": 0.6}}
TAU_MAX = 3.0  # the joint motors' bound of the shipped [plant] [N·m]


def _planner(trajopt=None):
    scenario = load("line", {**SHORT, "planner": {"trajopt": dict(trajopt or {})}})
    model = nominal_model(scenario)
    payload = (scenario.plant.payload_mass, scenario.plant.payload_net_weight)
    settings = TrajoptSettings.from_table(scenario.table["planner"].get("trajopt"))
    return build_trajopt_planner(model, scenario.planner, settings, payload)


def _joint_torque(planner):
    """|τ_m| of the optimum at the collocation points (n_p, n) [N·m]."""
    assert planner.last_result is not None
    return np.abs(planner.last_result.evaluation.effort[:, -3:])


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("joint_torque_margin", -0.5,
         "planner.trajopt.joint_torque_margin: must be in [0, 10] [N·m], got -0.5"),
        ("joint_torque_margin", "1", "planner.trajopt.joint_torque_margin: expected a number"),
        ("final_rest", "yes", "planner.trajopt.final_rest: expected true or false, got 'yes'"),
        ("final_rest", 1, "planner.trajopt.final_rest: expected true or false, got 1"),
        ("declared_current", "ocean",
         "planner.trajopt.declared_current: expected one of ['none', 'paper'], got 'ocean'"),
    ],
)  # fmt: skip
def test_bad_values_are_refused_at_load_naming_the_field(key, value, needle):
    with pytest.raises(ParameterError) as info:
        load("line", {"planner": {"trajopt": {key: value}}})
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


def test_a_margin_of_the_whole_bound_is_refused_with_the_joints_half_range():
    planner = _planner({"joint_torque_margin": 3.0})
    with pytest.raises(ParameterError) as info:
        planner.problem()
    assert "planner.trajopt.joint_torque_margin: must be below the joints' half range 3" in str(
        info.value
    )


def test_the_margin_binds_in_the_plan():
    free = _planner()
    free.run()
    # without the margin the short line's q2 torque reaches the μ_a rule's 0.9 × 3 N·m
    assert _joint_torque(free).max() > 2.6
    margin = 0.5
    held = _planner({"joint_torque_margin": margin})
    plan = held.run()
    assert plan.sqp_status == "optimal", plan.message
    tau = _joint_torque(held)
    tol = TAU_MAX * held.settings.feasibility_tolerance
    assert tau.max() <= TAU_MAX - margin + tol
    assert tau.max() >= TAU_MAX - margin - 1e-3  # it binds: the plan sits at the new bound
    # the rows carry it: the joints' scaled bound is 1 − margin / τ_max, the thrusters' keep μ_a
    problem = held.problem()
    per_point = problem.upper.reshape(problem.n_points, problem.rows_per_point)
    n_t, n_j = held.plan_model.thrusters.n_thrusters, held.plan_model.thrusters.n_joints
    joints = per_point[:, 6 + n_t : 6 + n_t + n_j]
    np.testing.assert_allclose(joints, 1.0 - margin / TAU_MAX)
    np.testing.assert_allclose(per_point[:, 6 : 6 + n_t], 1.0 - held.settings.actuator_margin)


def test_final_rest_ends_the_plan_at_rest_and_the_default_does_not():
    free = _planner().run()
    assert np.abs(free.zeta[-1]).max() > 0.1  # the default's end is free: the arm still moves
    rest = _planner({"final_rest": True}).run()
    assert rest.sqp_status == "optimal", rest.message
    np.testing.assert_allclose(rest.zeta[-1], 0.0, atol=1e-8)
    assert rest.error_position.max() <= 1e-3


def test_a_declared_current_is_in_the_plans_predicted_effort():
    from uvms_opt.model.currents import paper_current

    planner = _planner({"declared_current": "paper"})
    plan = planner.run()
    assert plan.sqp_status == "optimal", plan.message
    model, current = planner.plan_model, paper_current()
    b_pinv = model.thrusters.B_pinv
    for k in (0, 60, 140, plan.time.size - 1):
        t = float(plan.time[k])
        tau = model.inverse_dynamics(plan.xi[k], plan.zeta[k], plan.zeta_dot[k],
                                     current.velocity(t), current.acceleration(t))  # fmt: skip
        np.testing.assert_allclose(plan.predicted_effort[k], b_pinv @ tau, atol=1e-6)
    # in still water the same plan's effort differs: the current is not a no-op
    still = b_pinv @ model.inverse_dynamics(plan.xi[60], plan.zeta[60], plan.zeta_dot[60])
    assert np.abs(still - plan.predicted_effort[60]).max() > 0.1
