"""A user's Task or Limit that breaks its contract: one-line library errors naming it and the field.

Each case is an input a new user gave the hierarchical planner (docs/extending.md);
the error must be a :class:`uvms_opt.exceptions.UvmsError` that names the task or
limit by its place and class and the field that is wrong, and nothing else.
"""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.planning import (
    Constraint,
    HierarchicalPlanner,
    Limit,
    Objective,
    PlannerConfig,
    QPTask,
    Task,
    build_hqp_planner,
    load_scenario,
)
from uvms_opt.planning.tasks import Configuration

N = 9  # 6 + 3 joints


@pytest.fixture(scope="module")
def shipped(model):
    return build_hqp_planner(model, PlannerConfig.from_scenario(load_scenario("line"),
                                                                variant="c2"))  # fmt: skip


class _Returns(Limit):
    """A limit answering whatever it is given."""

    name = "mine"

    def __init__(self, value):
        self.value = value

    def compute_qp_inequalities(self, step):
        return self.value


class _Gives(QPTask):
    """A task answering whatever it is given."""

    name = "mine"

    def __init__(self, value):
        self.value = value

    def compute_qp_objective(self, step):
        return self.value


class _Velocity(Task):
    """A velocity task with the shapes it is given."""

    name = "velocity"

    def __init__(self, gain=(1.0, 1.0), error=2, jacobian=(2, N), feedforward=2):
        self.gain = np.array(gain) if isinstance(gain, tuple) else gain
        self.error, self.jacobian, self.feedforward = error, jacobian, feedforward

    def compute_error(self, conf, t):
        return np.zeros(self.error)

    def compute_jacobian(self, conf):
        return np.zeros(self.jacobian)

    def compute_feedforward(self, t, dt):
        return np.zeros(self.feedforward)


def _stack(model, shipped, levels=None, limits=()):
    ee, coord, reg = shipped.levels
    planner = HierarchicalPlanner(model, levels or [ee, coord, reg], [*shipped.limits, *limits])
    return planner.build_stack(Configuration.of(model, model.initial_state()[0]), 1.0)


G2 = np.eye(N)[:2]
LIMITS = [
    (None, uvms_opt.ParameterError,
     r"limits\[3\] \(_Returns\)\.compute_qp_inequalities: expected a Constraint, got None"),
    ((G2, np.ones(2)), uvms_opt.ParameterError, r"expected a Constraint, got a tuple"),
    ({"G": 1}, uvms_opt.ParameterError, r"expected a Constraint, got a dict"),
    (Constraint(lb=[-1.0] * N), uvms_opt.ParameterError,
     r"\.compute_qp_inequalities\(\)\.lb: expected None or an array \(9,\), got a list"),
    (Constraint(ub=np.ones(3)), uvms_opt.DimensionError,
     r"\.compute_qp_inequalities\(\)\.ub: expected shape \(9,\), got \(3,\)"),
    (Constraint(G="x", h=np.ones(1)), uvms_opt.ParameterError,
     r"\(\)\.G: expected an array \(r, 9\) over ζ, got a str"),
    (Constraint(G=np.zeros(N), h=np.ones(1)), uvms_opt.ParameterError,
     r"\(\)\.G: expected an array \(r, 9\) over ζ, got an array of shape \(9,\)"),
    (Constraint(G=np.zeros((2, N + 1)), h=np.ones(2)), uvms_opt.DimensionError,
     r"\(\)\.G \(columns over ζ\): expected shape \(2, 9\), got \(2, 10\)"),
    (Constraint(G=G2, h=np.ones(3)), uvms_opt.DimensionError,
     r"\(\)\.h \(one entry per row of G\): expected shape \(2,\), got \(3,\)"),
    (Constraint(G=G2), uvms_opt.ParameterError, r"\(\)\.h: is None but G has 2 rows"),
    (Constraint(h=np.ones(2)), uvms_opt.ParameterError, r"\(\)\.G: is None but h is given"),
    (Constraint(G=G2, h=np.ones(2), labels=("a",)), uvms_opt.DimensionError,
     r"\(\)\.labels \(one per row of G\): expected shape \(2,\), got \(1,\)"),
]


@pytest.mark.parametrize(("answer", "error", "message"), LIMITS)
def test_a_limit_answering_garbage_is_named_with_the_wrong_field(model, shipped, answer, error,
                                                                 message):  # fmt: skip
    with pytest.raises(error, match=r"^limits\[3\] \(_Returns\)\.compute_qp_inequalities") as e:
        _stack(model, shipped, limits=[_Returns(answer)])
    assert e.match(message)
    assert "\n" not in str(e.value)


TASKS = [
    (None, uvms_opt.ParameterError,
     r"^levels\[1\]\[0\] \(_Gives\)\.compute_qp_objective: expected an Objective\(A, b\), "
     r"got None$"),
    ((G2, np.zeros(2)), uvms_opt.ParameterError, r"expected an Objective\(A, b\), got a tuple"),
    (Objective(np.zeros((2, N - 1)), np.zeros(2)), uvms_opt.DimensionError,
     r"\.compute_qp_objective\(\)\.A \(columns over ζ\): expected shape \(2, 9\), got \(2, 8\)"),
    (Objective(np.zeros((2, 7)), np.zeros(2), True), uvms_opt.DimensionError,
     r"\(\)\.A \(columns over the variables\): expected shape \(2, 8\), got \(2, 7\)"),
    (Objective(np.zeros((2, N)), np.zeros(3)), uvms_opt.DimensionError,
     r"\.compute_qp_objective\(\)\.b \(one entry per row of A\): expected shape \(2,\), "
     r"got \(3,\)"),
    (Objective(np.zeros(N), np.zeros(1)), uvms_opt.ParameterError,
     r"\(\)\.A: expected an array \(k, 9\) over ζ, got an array of shape \(9,\)"),
    (Objective(np.zeros((1, N)), [0.0]), uvms_opt.ParameterError,
     r"\(\)\.b: expected an array \(1,\), got a list"),
]


@pytest.mark.parametrize(("answer", "error", "message"), TASKS)
def test_a_task_answering_garbage_is_named_with_the_wrong_field(model, shipped, answer, error,
                                                                message):  # fmt: skip
    ee, coord, reg = shipped.levels
    with pytest.raises(error, match=r"^levels\[1\]\[0\] \(_Gives\)\.compute_qp_objective") as e:
        _stack(model, shipped, levels=[ee, [_Gives(answer)], coord, reg])
    assert e.match(message)


@pytest.mark.parametrize(
    ("task", "message"),
    [
        (_Velocity(error=3), r"\(_Velocity\)\.compute_error: expected an array of shape \(2,\) "
                             r"like gain, got shape \(3,\)"),
        (_Velocity(feedforward=1), r"\(_Velocity\)\.compute_feedforward: expected an array of "
                                   r"shape \(2,\)"),
        (_Velocity(jacobian=(2, N + 2)), r"\(_Velocity\)\.compute_jacobian: expected an array "
                                         r"\(2, 9\), one row per gain, got an array of shape "
                                         r"\(2, 11\)"),
        (_Velocity(jacobian=(3, N)), r"\(_Velocity\)\.compute_jacobian: expected an array "
                                     r"\(2, 9\)"),
    ],
)
def test_a_velocity_task_of_mismatched_shapes_names_the_method(model, shipped, task, message):
    ee, coord, reg = shipped.levels
    with pytest.raises(uvms_opt.ParameterError, match=r"^levels\[1\]\[0\] " + message):
        _stack(model, shipped, levels=[ee, [task], coord, reg])


def test_the_constructor_checks_levels_limits_solver_gains_and_weights(model, shipped):
    ee, coord, _ = shipped.levels
    cases = [
        (dict(levels=[ee, coord[0]]),
         r"^levels\[1\]: expected a list of tasks, got a CoordinationTask: write \[task\]$"),
        (dict(levels=ee[0]), r"^levels: expected a list of levels"),
        (dict(levels=[ee, []]), r"^levels\[1\]: expected a non-empty list of tasks \(QPTask\), "
                                r"got an empty list$"),
        (dict(levels=[ee, [object()]]), r"^levels\[1\]\[0\]: expected a task \(QPTask\), "
                                        r"got an object$"),
        (dict(limits=None), r"^limits: expected a list of Limit \(\(\) for none\), got None$"),
        (dict(limits=[object()]), r"^limits\[0\]: expected a Limit, got object$"),
        (dict(solver="daqp"), r"^solver: expected SolverSettings, HQPSettings or None"),
        (dict(levels=[ee, [_Velocity(gain=None)]]),
         r"^levels\[1\]\[0\] \(_Velocity\)\.gain: expected a finite array \(k,\) of gains >= 0"),
        (dict(levels=[ee, [_Velocity(gain=np.array([1.0, np.nan]))]]), r"\(_Velocity\)\.gain"),
        (dict(levels=[ee, [_Velocity(gain=[1.0, 1.0])]]), r"\(_Velocity\)\.gain: .* got a list"),
    ]
    for weight in (float("nan"), -1.0, 0.0, "x", np.ones((2, 2))):
        task = type("Weighted", (QPTask,), {"name": "w", "weight": weight,
                                            "compute_qp_objective": lambda self, step: None})
        cases.append((dict(levels=[ee, [task()]]), r"^levels\[1\]\[0\] \(Weighted\)\.weight: "))
    for kw, message in cases:
        args = {"levels": shipped.levels, "limits": shipped.limits, **kw}
        with pytest.raises(uvms_opt.ParameterError, match=message):
            HierarchicalPlanner(model, **args)


def test_a_class_weight_is_normalized_and_applied(model, shipped):
    ee, coord, reg = shipped.levels
    a = np.eye(N)[:2]
    task = type("Listed", (QPTask,), {"name": "listed", "weight": [2.0, 3.0],
                                      "compute_qp_objective": lambda _, s: Objective(a, a[:, 0])})()
    planner = HierarchicalPlanner(model, [ee, [task], coord, reg], shipped.limits)
    assert isinstance(task.weight, np.ndarray)
    stack = planner.build_stack(Configuration.of(model, model.initial_state()[0]), 1.0)
    weighted = np.array([2.0, 3.0])[:, None] * a
    np.testing.assert_array_equal(stack.levels[1].A, weighted[:, planner.index])
