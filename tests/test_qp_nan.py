"""No NaN through a QP: invalid data is refused by name, ``optimal`` means finite and feasible.

Issue 15's examples reproduced (``solve_daqp`` with NaN in q or P returned
``optimal`` and a NaN x; ``qp.solve`` with NaN in h returned ``optimal`` with
violation 0.0), then a bounded hypothesis fuzz over every QP entry point
(``qp.solve`` with each installed backend, ``solve_daqp``, ``DaqpBoxModel``,
both allocators) with NaN, ±inf and huge entries.
"""

from __future__ import annotations

import importlib
import math
import warnings
from collections.abc import Iterator

import numpy as np
import pytest
import qpsolvers
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import sparse

import uvms_opt
from uvms_opt.allocation import Fault, PseudoInverseAllocator, QPAllocator
from uvms_opt.exceptions import ParameterError, UvmsError
from uvms_opt.model.thrusters import ThrusterModel
from uvms_opt.qp import (
    INVALID_INPUT,
    QPResult,
    available_backends,
    check_finite,
    daqp_native,
    solve,
)
from uvms_opt.qp.daqp_native import DaqpBoxModel, solve_daqp

solve_module = importlib.import_module("uvms_opt.qp.solve")  # the module, not the function
BACKENDS = available_backends()
MAGNITUDE = "|entry| <= 1e+150"
UPPER = "entry >= -1e+150 (+inf: no bound)"
LOWER = "entry <= 1e+150 (-inf: no bound)"
SPECIALS = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e154, 1e-300)


@pytest.fixture(autouse=True)
def _quiet() -> Iterator[None]:
    """The backends' conversion and convergence warnings are not what is tested here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


@pytest.fixture(scope="module")
def th() -> ThrusterModel:
    return uvms_opt.load_model().thrusters


def _problem(**changes: object) -> qpsolvers.Problem:
    """min ½|x|² + 1ᵀx s.t. x₀ ≤ −2 (optimum (−2, −1, −1)), with fields replaced."""
    fields: dict[str, object] = {
        "P": np.eye(3),
        "q": np.ones(3),
        "G": np.array([[1.0, 0.0, 0.0]]),
        "h": np.array([-2.0]),
    }
    fields.update(changes)
    return qpsolvers.Problem(**fields)


def _poked(name: str, index: tuple[int, ...], value: float) -> qpsolvers.Problem:
    problem = _problem(lb=-10.0 * np.ones(3), ub=10.0 * np.ones(3))
    array = getattr(problem, name).copy()
    array[index] = value
    setattr(problem, name, array)
    return problem


# ----------------------------------------------------------------------------- the examples
def test_solve_daqp_with_nan_in_q_or_p_is_invalid_input_not_optimal() -> None:
    q = np.ones(3)
    q[1] = math.nan
    res = solve_daqp(_problem(q=q))
    # before: status "optimal", x = [-1, nan, -1]
    assert res.status == "invalid input: problem.q: nan at [1] (|entry| <= 1e+150)"
    assert res.x is None and not res.found
    P = np.eye(3)
    P[0, 1] = P[1, 0] = math.nan
    res = solve_daqp(_problem(P=P))
    # before: status "optimal" with the x of the NaN-free problem
    assert res.status == "invalid input: problem.P: nan at [0, 1] (|entry| <= 1e+150)"
    assert res.x is None


@pytest.mark.parametrize("backend", BACKENDS)
def test_solve_with_nan_in_h_is_invalid_input_for_every_backend(backend: str) -> None:
    # before: "optimal" with violation 0.0 (Python's max() dropped the NaN) for daqp,
    # clarabel and proxqp, "infeasible" or a backend's exception text for the others
    res = solve(_problem(h=np.array([math.nan])), backend)
    assert res.status == "invalid input: problem.h: nan at [0] (entry >= -1e+150 (+inf: no bound))"
    assert res.x is None and not res.found and res.backend == backend


@pytest.mark.parametrize(
    ("name", "index", "value", "accepted"),
    [
        ("P", (2, 2), math.inf, MAGNITUDE),
        ("P", (0, 0), 1e300, MAGNITUDE),
        ("q", (0,), -math.inf, MAGNITUDE),
        ("G", (0, 1), math.nan, MAGNITUDE),
        ("G", (0, 1), -1e151, MAGNITUDE),
        ("h", (0,), -math.inf, UPPER),
        ("h", (0,), -1e200, UPPER),
        ("lb", (1,), math.inf, LOWER),
        ("lb", (1,), math.nan, LOWER),
        ("ub", (2,), -math.inf, UPPER),
    ],
)
def test_every_argument_is_named(
    name: str, index: tuple[int, ...], value: float, accepted: str
) -> None:
    where = ", ".join(map(str, index))
    expected = f"{INVALID_INPUT}: problem.{name}: {value} at [{where}] ({accepted})"
    assert solve(_poked(name, index, value)).status == expected
    assert solve_daqp(_poked(name, index, value)).status == expected
    assert check_finite(_poked(name, index, value)) == expected


def test_equalities_and_the_warm_start_are_checked() -> None:
    problem = _problem(A=np.array([[0.0, 1.0, 0.0]]), b=np.array([math.nan]))
    assert solve(problem).status == "invalid input: problem.b: nan at [0] (|entry| <= 1e+150)"
    problem = _problem(A=np.array([[0.0, math.inf, 0.0]]), b=np.array([0.0]))
    assert solve(problem).status == "invalid input: problem.A: inf at [0, 1] (|entry| <= 1e+150)"
    warm = np.array([0.0, math.nan, 0.0])
    assert solve(_problem(), "osqp" if "osqp" in BACKENDS else "daqp", initvals=warm).status == (
        "invalid input: initvals: nan at [1] (|entry| <= 1e+150)"
    )


def test_a_sparse_matrix_is_checked_on_its_entries() -> None:
    P = sparse.csc_matrix(np.diag([1.0, math.nan, 1.0]))
    assert check_finite(_problem(P=P)) == "invalid input: problem.P: nan at [1] (|entry| <= 1e+150)"
    assert check_finite(_problem(P=sparse.csc_matrix(np.eye(3)))) is None


def test_a_huge_entry_is_refused() -> None:
    # before: proxqp iterated for 20-120 s on P = 1e300 (its square overflows), the
    # others answered "infeasible" to a feasible problem
    problem = _problem(P=np.array([[1e300]]), q=np.array([8.2]), G=np.array([[0.33]]),
                       h=np.array([-1.3]))  # fmt: skip
    for backend in BACKENDS:
        assert solve(problem, backend).status == (
            f"invalid input: problem.P: 1e+300 at [0, 0] ({MAGNITUDE})"
        )


def test_infinite_bounds_mean_no_bound() -> None:
    # +inf in h and ub, -inf in lb (or beyond 1e150): the constraint is absent
    for solver in (lambda p: solve(p), solve_daqp):
        problem = _problem(
            G=np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
            h=np.array([-2.0, math.inf]),
            lb=np.array([-math.inf, -1e300, -math.inf]),
            ub=np.array([math.inf, 5.0, math.inf]),
        )
        res = solver(problem)
        assert res.status == "optimal"
        np.testing.assert_allclose(res.x, [-2.0, -1.0, -1.0], atol=1e-9)


def test_the_violation_is_nan_aware() -> None:
    x = np.array([-2.0, -1.0, -1.0])
    problem = _problem()
    problem.h = np.array([math.nan])
    # Python's max(0.0, nan) is 0.0, np.nanmax would drop it: a NaN residual is no bound
    assert solve_module._violation(problem, x) == math.inf
    problem = _problem(lb=np.array([0.0, math.nan, 0.0]))
    assert solve_module._violation(problem, x) == math.inf
    box = (np.full(3, -5.0), np.full(3, 5.0))
    assert daqp_native._violation(x, *box, np.ones((1, 3)), np.array([math.nan])) == math.inf
    nan_x = np.array([math.nan, 0.0, 0.0])
    assert daqp_native._violation(nan_x, *box, np.zeros((0, 3)), np.zeros(0)) == math.inf
    assert solve_module._violation(_problem(), x) == 0.0


def test_a_non_finite_solution_is_a_failure_not_infeasible(monkeypatch: pytest.MonkeyPatch) -> None:
    # a backend that says "found" with a NaN point: failed, with no x
    def nan_solution(problem: qpsolvers.Problem, **_: object) -> qpsolvers.Solution:
        sol = qpsolvers.Solution(problem)
        sol.found, sol.x = True, np.full(3, math.nan)
        return sol

    monkeypatch.setattr(solve_module.qpsolvers, "solve_problem", nan_solution)
    res = solve(_problem())
    assert res.status == "failed: daqp returned a non-finite x" and res.x is None


def test_daqp_box_model_refuses_what_it_cannot_solve() -> None:
    with pytest.raises(ParameterError, match=r"^P: must be finite, \|entry\| <= 1e\+150"):
        DaqpBoxModel(np.diag([1.0, math.nan]), -np.ones(2), np.ones(2))
    with pytest.raises(ParameterError, match=r"^upper: must be finite"):
        DaqpBoxModel(np.eye(2), -np.ones(2), np.array([1.0, math.inf]))
    box = DaqpBoxModel(np.eye(2), -np.ones(2), np.ones(2))
    box.f[:] = [math.nan, 0.0]
    assert box.solve() == (None, "invalid input: f: nan at [0] (|entry| <= 1e+150)")
    box.f[:] = [0.5, -math.inf]
    assert box.solve(-np.ones(2), np.ones(2)) == (
        None,
        "invalid input: f: -inf at [1] (|entry| <= 1e+150)",
    )
    box.f[:] = [0.5, 0.0]
    assert box.solve(np.array([0.0, math.nan]), np.ones(2)) == (
        None, "invalid input: lb: nan at [1] (entry <= 1e+150 (-inf: no bound))"
    )  # fmt: skip
    x, status = box.solve()
    assert status == "optimal"
    np.testing.assert_allclose(x, [-0.5, 0.0])
    box.f[:] = [1e200, 0.0]  # finite, but beyond MAX_ENTRY
    assert box.solve() == (None, f"invalid input: f: 1e+200 at [0] ({MAGNITUDE})")
    box.f[:] = [0.5, 0.0]
    assert box.solve(np.array([1.0, 0.0]), np.array([-1.0, 1.0])) == (None, "infeasible")
    box.f[:] = [math.nan, 0.0]  # set up again on the default box, not on this empty one
    assert box.solve(np.array([1.0, 0.0]), np.array([-1.0, 1.0]))[1].startswith(INVALID_INPUT)
    # the allocator's hot path (check=False) leaves the checks to its caller
    box.f[:] = [0.5, 0.0]
    assert box.solve(check=False)[1] == "optimal"


# ----------------------------------------------------------------------------- allocators
def _u(th: ThrusterModel, index: int, value: float) -> np.ndarray:
    u = np.full(th.B.shape[0], 5.0)
    u[index] = value
    return u


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_allocators_refuse_a_non_finite_command(th: ThrusterModel, value: float) -> None:
    allocators = [QPAllocator(th), QPAllocator(th, fast_path=False), PseudoInverseAllocator(th)]
    for alloc in allocators:
        res = alloc.allocate(_u(th, 4, value))
        # before: the pseudo-inverse gave a NaN F_td with status "saturated" (ok)
        assert res.status == f"invalid input: u_c: {value} at [4] (|entry| <= 1e+150)", type(alloc)
        assert not res.ok
        np.testing.assert_array_equal(res.f_td, np.zeros(th.n_inputs))
        assert np.all(np.isfinite(res.tau))
        assert alloc.allocate(_u(th, 4, 1.0)).ok  # the next call is served


def test_an_overflowing_command_is_invalid_input(th: ThrusterModel) -> None:
    res = QPAllocator(th).allocate(_u(th, 0, 1e200))
    assert res.status == f"invalid input: u_c: 1e+200 at [0] ({MAGNITUDE})" and not res.ok
    res = QPAllocator(th).allocate(np.full(th.B.shape[0], 0.9e150))  # each entry in range
    assert res.status == "invalid input: u_c: |u_c| = 2.7e+150 (|u_c| <= 1e+150)"
    assert np.all(np.isfinite(res.f_td))


def test_the_safe_command_keeps_the_rate_bound_and_stuck_actuators(th: ThrusterModel) -> None:
    alloc = QPAllocator(th, rate_limit=True, fault=[Fault(2, 10.0)])
    alloc.reset(np.full(th.n_inputs, 30.0))
    lb, ub = alloc.bounds()
    res = alloc.allocate(_u(th, 0, math.nan))
    assert res.status.startswith(INVALID_INPUT)
    # toward zero by at most the rate bound; the stuck thruster at its value
    expected = np.clip(np.zeros(th.n_inputs), lb, ub)
    expected[2] = 10.0
    np.testing.assert_allclose(res.f_td, expected)
    assert res.f_td[0] == pytest.approx(30.0 - alloc.rate_bound[0])


# ----------------------------------------------------------------------------- fuzz
@st.composite
def problems(draw: st.DrawFn, equalities: bool = True) -> qpsolvers.Problem:
    """A small QP (convex by construction), a few of its entries replaced by special values."""
    n = draw(st.integers(1, 5))
    m = draw(st.integers(0, 4))
    p = draw(st.integers(0, 2)) if equalities else 0
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(n, n))
    fields: dict[str, np.ndarray | None] = {
        "P": L @ L.T + draw(st.sampled_from([0.0, 1e-3, 1.0])) * np.eye(n),
        "q": rng.normal(size=n) * 10.0,
        "G": rng.normal(size=(m, n)) if m else None,
        "h": rng.normal(size=m) if m else None,
        "A": rng.normal(size=(p, n)) if p else None,
        "b": rng.normal(size=p) if p else None,
        "lb": -rng.uniform(0.0, 5.0, n) if draw(st.booleans()) else None,
        "ub": rng.uniform(0.0, 5.0, n) if draw(st.booleans()) else None,
    }
    present = [k for k, v in fields.items() if v is not None]
    for _ in range(draw(st.integers(0, 2))):
        name = draw(st.sampled_from(present))
        array = np.array(fields[name])
        flat = draw(st.integers(0, array.size - 1))
        array.flat[flat] = draw(st.sampled_from(SPECIALS))
        fields[name] = array
    return qpsolvers.Problem(**fields)


def _violation(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    """The largest violation at x, computed here apart from the library (NaN: inf)."""
    parts = [np.zeros(1)]
    if problem.G is not None:
        parts.append(problem.G @ x - problem.h)
    if problem.A is not None:
        parts.append(np.abs(problem.A @ x - problem.b))
    if problem.lb is not None:
        parts.append(problem.lb - x)
    if problem.ub is not None:
        parts.append(x - problem.ub)
    r = np.concatenate(parts)
    return math.inf if np.isnan(r).any() else float(r.max())


def assert_honest(problem: qpsolvers.Problem, res: QPResult, tolerance: float = 1e-6) -> None:
    """``optimal`` only with a finite x within tolerance; a refused input is named."""
    if res.found:
        assert res.x is not None and np.all(np.isfinite(res.x)), res
        assert _violation(problem, res.x) <= tolerance, res
    else:
        assert res.status.startswith(("infeasible", "failed: ", f"{INVALID_INPUT}: problem.")), res
    if check_finite(problem) is not None:
        assert res.status == check_finite(problem)


FUZZ = settings(
    max_examples=60, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
@FUZZ
@given(problem=problems())
def test_fuzz_solve(backend: str, problem: qpsolvers.Problem) -> None:
    try:
        res = solve(problem, backend)
    except UvmsError:  # the library's own documented errors only
        return
    assert_honest(problem, res)


@settings(FUZZ, max_examples=300)
@given(problem=problems(equalities=False))
def test_fuzz_solve_daqp(problem: qpsolvers.Problem) -> None:
    try:
        res = solve_daqp(problem)
    except UvmsError:
        return
    assert_honest(problem, res)


commands = st.lists(
    st.tuples(st.integers(0, 8), st.sampled_from((*SPECIALS, 0.0, 3.0, -40.0, 200.0))),
    min_size=1, max_size=4,
)  # fmt: skip


@settings(FUZZ, max_examples=150)
@given(calls=commands, rate_limit=st.booleans(), which=st.sampled_from(["daqp", "qp", "pinv"]))
def test_fuzz_allocators(
    th: ThrusterModel, calls: list[tuple[int, float]], rate_limit: bool, which: str
) -> None:
    if which == "pinv":
        alloc: QPAllocator | PseudoInverseAllocator = PseudoInverseAllocator(th)
    else:
        backend = "daqp" if which == "daqp" else next(b for b in BACKENDS if b != "daqp")
        alloc = QPAllocator(th, backend, rate_limit=rate_limit)
    rng = np.random.default_rng(len(calls))
    for index, value in calls:
        u = rng.normal(size=th.B.shape[0]) * 30.0
        u[index] = value
        res = alloc.allocate(u)
        # whatever the command, F_td is finite and inside the actuators' range
        assert np.all(np.isfinite(res.f_td)) and np.all(np.isfinite(res.tau))
        assert np.all(res.f_td >= th.lower) and np.all(res.f_td <= th.upper)
        if not np.all(np.isfinite(u)):
            assert res.status.startswith(f"{INVALID_INPUT}: u_c: ") and not res.ok


# ----------------------------------------------------------------- data that are not real numbers
_NOT_REAL = {
    "complex": (np.array([1 + 1j, 0.0, 0.0]), "complex128"),
    "object None": (np.array([1.0, None, 0.0], dtype=object), "object"),
    "object floats": (np.array([1.0, 2.0, 0.0], dtype=object), "object"),
    "str": (np.array(["1", "2", "0"]), "<U1"),
    "bool": (np.ones(3, dtype=bool), "bool"),
}


@pytest.mark.parametrize("backend", ["daqp-native", *BACKENDS])
@pytest.mark.parametrize("case", sorted(_NOT_REAL))
def test_a_q_of_no_real_dtype_is_invalid_input(backend: str, case: str) -> None:
    q, dtype = _NOT_REAL[case]
    problem = _problem(q=q)
    # before: complex x "optimal" (clarabel, scs), the imaginary part dropped (highs,
    # osqp), raw TypeError (proxqp, clarabel), "failed: daqp: TypingError"
    res = solve_daqp(problem) if backend == "daqp-native" else solve(problem, backend)
    assert res.status == f"invalid input: problem.q: expected real numbers, got dtype {dtype}"
    assert res.x is None


@pytest.mark.parametrize("backend", ["daqp-native", *BACKENDS])
def test_a_bool_p_is_invalid_input(backend: str) -> None:
    problem = _problem(P=np.eye(3, dtype=bool))
    res = solve_daqp(problem) if backend == "daqp-native" else solve(problem, backend)
    assert res.status == "invalid input: problem.P: expected real numbers, got dtype bool"


@pytest.mark.parametrize("backend", ["daqp-native", *BACKENDS])
def test_int_data_are_solved_as_float64_by_every_backend(backend: str) -> None:
    problem = _problem(P=np.eye(3, dtype=int), q=np.ones(3, dtype=np.int32),
                       G=np.array([[1, 0, 0]]), h=np.array([-2]))  # fmt: skip
    # before: daqp "failed: Buffer dtype mismatch", the others optimal
    res = solve_daqp(problem) if backend == "daqp-native" else solve(problem, backend)
    assert res.status == "optimal"
    assert res.x is not None
    np.testing.assert_allclose(res.x, [-2.0, -1.0, -1.0], atol=1e-5)


def test_a_warm_start_of_no_real_dtype_is_invalid_input() -> None:
    res = solve(_problem(), "daqp", initvals=np.zeros(3, dtype=complex))
    assert res.status == "invalid input: initvals: expected real numbers, got dtype complex128"


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_indefinite_p_is_invalid_input(backend: str) -> None:
    problem = qpsolvers.Problem(P=np.diag([1.0, -1.0]), q=np.array([1.0, -1.0]))
    # before: "optimal" on clarabel, proxqp, scs (the problem is unbounded)
    res = solve(problem, backend)
    assert res.status.startswith(
        "invalid input: problem.P: not positive semidefinite: smallest eigenvalue -1 "
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_non_symmetric_p_is_invalid_input(backend: str) -> None:
    problem = qpsolvers.Problem(P=np.array([[1.0, 5.0], [-5.0, 1.0]]), q=np.array([1.0, -1.0]))
    # before: backends disagreed (each reads another triangle of P)
    res = solve(problem, backend)
    assert res.status.startswith("invalid input: problem.P: not symmetric: |P - Pᵀ| = 10 at [0, 1]")


def test_a_semidefinite_p_within_rounding_is_solved() -> None:
    J = np.random.default_rng(3).normal(size=(4, 9))
    P = J.T @ J  # rank 4: five eigenvalues ~1e-15, of either sign
    P = P + 1e-12 * np.triu(np.ones((9, 9)), 1)  # asymmetric by 1e-12 (relative ~1e-13)
    res = solve(qpsolvers.Problem(P=P, q=J.T @ np.ones(4)), "daqp")
    assert not res.status.startswith(INVALID_INPUT), res.status


def test_a_sparse_indefinite_p_is_invalid_input() -> None:
    problem = qpsolvers.Problem(P=sparse.csc_matrix(np.diag([1.0, -1.0])), q=np.ones(2))
    assert solve(problem, "clarabel").status.startswith(
        "invalid input: problem.P: not positive semidefinite"
    )


@pytest.mark.parametrize("case", sorted(_NOT_REAL))
def test_allocators_refuse_a_command_of_no_real_dtype(th: ThrusterModel, case: str) -> None:
    m = th.B.shape[0]
    values = {
        "complex": np.ones(m) + 1j,
        "object None": np.array([None] * m),
        "object floats": np.ones(m).astype(object),
        "str": np.array(["1"] * m),
        "bool": np.ones(m, dtype=bool),
    }[case]
    dtype = {"complex": "complex128", "str": "<U1", "bool": "bool"}.get(case, "object")
    for allocator in (QPAllocator(th), QPAllocator(th, "osqp"), PseudoInverseAllocator(th)):
        res = allocator.allocate(values)  # before: "ok"
        assert res.status == f"invalid input: u_c: expected real numbers, got dtype {dtype}"
        assert not res.ok
        np.testing.assert_array_equal(res.f_td, np.clip(np.zeros(th.n_inputs), th.lower, th.upper))
