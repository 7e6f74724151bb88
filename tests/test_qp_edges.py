"""Issue 15's small defects at the solver entry points: a bad t, n = 0, a Scenario given.

- a t that is not a time is one ``invalid input: t: …`` line, from the HQP step
  and from the allocators alike (a string t used to raise a message of its own,
  a 0-d array t a raw ``TypeError``);
- a problem of no variable is answered the same by every installed backend
  (before: ``optimal``, ``infeasible`` or ``failed`` by backend);
- ``PlannerConfig.from_scenario`` takes a loaded Scenario (before:
  ``AttributeError``);
- proxqp calls an infeasible 1-variable problem infeasible within an iteration
  limit a caller sets (the default is proxsuite's: docs/reliability.md, "Solvers").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator

import numpy as np
import pytest
import qpsolvers

import uvms_opt
from uvms_opt.allocation import PseudoInverseAllocator, QPAllocator
from uvms_opt.exceptions import ArgumentTypeError, ParameterError, UvmsError
from uvms_opt.planning import PlannerConfig, load_scenario
from uvms_opt.planning.hqp import build_hqp_planner
from uvms_opt.qp import available_backends, solve
from uvms_opt.qp.checks import InvalidInputError, check_time, time_status
from uvms_opt.qp.daqp_native import DaqpBoxModel, solve_daqp
from uvms_opt.sim import load


@pytest.fixture(autouse=True)
def _quiet() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


@pytest.fixture(scope="module")
def model():
    return uvms_opt.load_model()


@pytest.fixture(scope="module")
def planner(model):
    config = PlannerConfig.from_scenario(load_scenario("line"), variant="c1")
    return build_hqp_planner(model, config)


NOT_TIMES = ["0", "abc", None, [0.0], np.array(0.0), np.array([0.0]), 1 + 0j]


@pytest.mark.parametrize("t", NOT_TIMES, ids=repr)
def test_a_t_that_is_not_a_number_is_one_invalid_input_line(planner, model, t) -> None:
    xi = model.initial_state()[0]
    with pytest.raises(ArgumentTypeError) as info:
        planner.step(xi, t)  # type: ignore[arg-type]
    line = str(info.value)
    assert line.startswith("invalid input: t: ") and "\n" not in line
    assert isinstance(info.value, UvmsError) and isinstance(info.value, TypeError)
    assert info.value.field == "t"
    if t is None:  # an allocator takes t = None: no fault of its needs the time
        return
    for alloc in (QPAllocator(model.thrusters), PseudoInverseAllocator(model.thrusters)):
        with pytest.raises(ArgumentTypeError) as same:
            alloc.allocate(np.zeros(9), t)  # type: ignore[arg-type]
        assert str(same.value) == line  # the same line from every entry point


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_a_nan_or_infinite_t_is_the_steps_status_and_the_allocators_error(planner, model, t):
    xi = model.initial_state()[0]
    _, res = planner.step(xi, t)
    status = f"invalid input: t: {float(t)} (a finite time [s])"
    assert res.status == status == time_status(t)
    for backend in ("daqp", "clarabel"):
        alloc = QPAllocator(model.thrusters, backend=backend)
        with pytest.raises(InvalidInputError) as info:
            alloc.allocate(np.zeros(9), t)
        assert str(info.value) == status and isinstance(info.value, ParameterError)
    with pytest.raises(InvalidInputError, match=r"^invalid input: t: "):
        PseudoInverseAllocator(model.thrusters).allocate(np.zeros(9), t)


def test_valid_times_still_pass(planner, model) -> None:
    xi = model.initial_state()[0]
    for t in (0.0, 0, np.float64(0.5), np.int64(1), np.float32(0.25)):
        _, res = planner.step(xi, t)
        assert res.status in ("optimal", "relaxed"), (t, res.status)
        assert check_time(t) == float(t)
        assert QPAllocator(model.thrusters).allocate(np.zeros(9), t).ok
    assert check_time(math.inf, finite=False) == math.inf  # "every fault that ever starts"


def _empty(**kw) -> qpsolvers.Problem:
    return qpsolvers.Problem(np.zeros((0, 0)), np.zeros(0), **kw)


@pytest.mark.parametrize("backend", available_backends())
def test_a_problem_of_no_variable_is_answered_alike_by_every_backend(backend) -> None:
    feasible = [
        _empty(),
        _empty(G=np.zeros((2, 0)), h=np.array([1.0, 0.0])),
        _empty(A=np.zeros((1, 0)), b=np.zeros(1)),
        _empty(lb=np.zeros(0), ub=np.zeros(0)),
    ]
    for p in feasible:
        r = solve(p, backend)
        assert r.status == "optimal" and r.x is not None and r.x.shape == (0,)
        assert r.violation == 0.0 and r.backend == backend
    for p in (_empty(G=np.zeros((2, 0)), h=np.array([1.0, -1.0])),
              _empty(A=np.zeros((1, 0)), b=np.ones(1))):  # fmt: skip
        r = solve(p, backend)
        assert r.status == "infeasible" and r.x is None
    r = solve(_empty(G=np.zeros((1, 0)), h=np.array([math.nan])), backend)
    assert r.status.startswith("invalid input: problem.h: nan")  # checked before n = 0


def test_the_daqp_entry_points_on_no_variable() -> None:
    assert solve_daqp(_empty()).status == "optimal"
    assert solve_daqp(_empty(G=np.zeros((1, 0)), h=-np.ones(1))).status == "infeasible"
    with pytest.raises(ParameterError, match=r"^P: a box model needs at least one variable"):
        DaqpBoxModel(np.zeros((0, 0)), np.zeros(0), np.zeros(0))


@pytest.mark.parametrize("name", ["line", "circle", "tight", "fault"])
def test_from_scenario_takes_a_loaded_scenario(name) -> None:
    sc = load(name)
    cfg = PlannerConfig.from_scenario(sc)
    assert cfg.trajectory is sc.planner.trajectory
    for f, v in vars(sc.planner).items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(getattr(cfg, f), v)
        elif f != "trajectory":
            assert getattr(cfg, f) == v, f
    assert PlannerConfig.from_scenario(sc, variant="c2").variant == "c2"
    table = PlannerConfig.from_scenario(load_scenario(name))  # the raw table as before
    np.testing.assert_array_equal(table.K_zeta, cfg.K_zeta)


def test_from_scenario_refuses_anything_else_in_one_line() -> None:
    for bad in (3, "line", None):
        with pytest.raises(ArgumentTypeError, match=r"^scenario: expected a scenario table"):
            PlannerConfig.from_scenario(bad)


@pytest.mark.skipif("proxqp" not in available_backends(), reason="proxsuite not installed")
def test_proxqp_calls_the_infeasible_one_variable_problem_infeasible() -> None:
    p = qpsolvers.Problem(np.eye(1), np.array([-8.0]), A=np.array([[-1.25]]),
                          b=np.array([1.08]), lb=np.array([10.0]))  # fmt: skip
    assert solve(p, "proxqp", options={"max_iter": 1000}).status == "infeasible"
