"""Tests of uvms_opt.qp: a caller's error raises naming the argument, a solver's is a status."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from uvms_opt.allocation import qp as allocation_qp
from uvms_opt.exceptions import ArgumentTypeError, DimensionError, ParameterError
from uvms_opt.qp import available_backends, check_problem, solve
from uvms_opt.qp.daqp_native import DAQP_EXIT_FLAGS, DaqpBoxModel, daqp_status, solve_daqp


def _problem(**changes: object) -> qpsolvers.Problem:
    """min ½|x|² + 1ᵀx s.t. x₀ ≤ −2 (optimum x = (−2, −1, −1)), with fields replaced."""
    fields: dict[str, object] = {
        "P": np.eye(3),
        "q": np.ones(3),
        "G": np.array([[1.0, 0.0, 0.0]]),
        "h": np.array([-2.0]),
    }
    fields.update(changes)
    return qpsolvers.Problem(**fields)


def _with(problem: qpsolvers.Problem, **fields: object) -> qpsolvers.Problem:
    """``problem`` with attributes set after construction (qpsolvers reshapes in __init__)."""
    for name, value in fields.items():
        setattr(problem, name, value)
    return problem


def test_a_well_formed_problem_is_solved() -> None:
    res = solve(_problem())
    assert res.found
    np.testing.assert_allclose(res.x, [-2.0, -1.0, -1.0], atol=1e-9)
    assert check_problem(_problem()) == 3


@pytest.mark.parametrize(
    ("changes", "field", "expected", "actual"),
    [
        ({"q": np.ones(2)}, "problem.P", (2, 2), (3, 3)),
        ({"P": np.eye(4)}, "problem.P", (3, 3), (4, 4)),
        ({"G": np.ones((1, 4))}, "problem.G", (1, 3), (1, 4)),
        ({"h": np.ones(2)}, "problem.h", (1,), (2,)),
        ({"lb": np.zeros(2)}, "problem.lb", (3,), (2,)),
        ({"ub": np.zeros(4)}, "problem.ub", (3,), (4,)),
        ({"A": np.ones((2, 2)), "b": np.ones(2)}, "problem.A", (2, 3), (2, 2)),
    ],
)
def test_wrong_shapes_raise_naming_the_field(
    changes: dict[str, object], field: str, expected: tuple[int, ...], actual: tuple[int, ...]
) -> None:
    # Before the check, daqp called these "infeasible" or "unbounded" (or solved the wrong lb).
    for call in (lambda: solve(_problem(**changes)), lambda: solve(_problem(**changes), "osqp")):
        with pytest.raises(DimensionError) as info:
            call()
        assert (info.value.name, info.value.expected, info.value.actual) == (
            field,
            expected,
            actual,
        )
        assert field in str(info.value)


def test_wrong_warm_start_and_half_pairs_raise() -> None:
    with pytest.raises(DimensionError, match="initvals"):
        solve(_problem(), "osqp", initvals=np.zeros(5))
    with pytest.raises(ParameterError, match=r"problem\.h: missing"):
        solve(_problem(h=None))
    with pytest.raises(ParameterError, match=r"problem\.A: missing"):
        solve(_problem(b=np.ones(1)))


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: solve("not a problem"), "problem"),  # type: ignore[arg-type]
        (lambda: solve(_with(_problem(), q=[1.0, 1.0, 1.0])), "problem.q"),
        (lambda: solve(_problem(), options=[("max_iter", 3)]), "options"),  # type: ignore[arg-type]
        (lambda: solve(_problem(), options={"no_such_option": 1}), "options"),
        (lambda: solve(_problem(), tolerance="1e-6"), "tolerance"),  # type: ignore[arg-type]
    ],
)
def test_a_callers_type_error_raises_naming_the_argument(call, field: str) -> None:
    # Before: "failed: TypeError: ..." or "failed: AttributeError: ..." as a status.
    with pytest.raises(ArgumentTypeError) as info:
        call()
    assert info.value.field == field
    assert isinstance(info.value, TypeError)


def test_bad_tolerance_raises() -> None:
    for tol in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match="tolerance"):
            solve(_problem(), tolerance=tol)


def test_a_solvers_failure_is_still_a_status() -> None:
    infeasible = _problem(G=np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), h=np.array([-1.0, -1.0]))
    assert solve(infeasible).status == "infeasible"
    assert solve_daqp(infeasible).status == "infeasible"
    if "osqp" in available_backends():
        # a non-convex P is refused before osqp (which would raise) sees it
        res = solve(_problem(P=-np.eye(3)), "osqp")
        assert res.status.startswith("invalid input: problem.P: not positive semidefinite")
        assert not res.found
    res = solve(_problem(), options={"iter_limit": 0})
    assert not res.found  # daqp at an iteration limit of 0: a reported outcome


def test_solve_daqp_names_a_malformed_problem_it_fails_on() -> None:
    with pytest.raises(DimensionError, match=r"problem\.G"):
        solve_daqp(_problem(G=np.ones((1, 4))))
    with pytest.raises(ParameterError, match=r"problem\.A"):
        solve_daqp(_problem(A=np.ones((1, 3)), b=np.ones(1)))


def test_one_daqp_exit_flag_table_for_both_callers() -> None:
    # the allocator's native path is the DaqpBoxModel of uvms_opt.qp, with no table of its own
    assert allocation_qp.DaqpBoxModel is DaqpBoxModel
    tables = [v for v in vars(allocation_qp).values() if isinstance(v, dict) and -1 in v]
    assert tables == []
    assert set(DAQP_EXIT_FLAGS) == {-1, -2, -3, -4, -5, -6}
    assert daqp_status(-1) == "infeasible"
    assert all(daqp_status(f).startswith("failed: daqp: ") for f in range(-6, -1))
    assert daqp_status(-42) == "failed: daqp exit flag -42"
    box = DaqpBoxModel(np.eye(2), -np.ones(2), np.ones(2))
    box.f[:] = [4.0, -0.5]
    x, status = box.solve()
    assert status == "optimal"
    np.testing.assert_allclose(x, [-1.0, 0.5])
    x, status = box.solve(np.zeros(2), np.ones(2))
    np.testing.assert_allclose(x, [0.0, 0.5])
    assert box.solve()[0] == pytest.approx([-1.0, 0.5])  # back to the default box
    box.model.settings = {"iter_limit": 0}
    assert box.solve(np.full(2, 0.7), np.ones(2)) == (None, DAQP_EXIT_FLAGS[-4])
    assert (
        solve_daqp(
            _problem(G=np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), h=np.array([-1.0, -1.0]))
        ).status
        == DAQP_EXIT_FLAGS[-1]
    )
