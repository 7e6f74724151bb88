"""QP backends by name, through qpsolvers, with the outcome as a typed result.

Every QP of the library (the hierarchical planner's levels, the thruster
allocation) is built as a :class:`qpsolvers.Problem` apart from being solved
(so benchmarks and tests solve the very problems the library builds) and solved
by :func:`solve` with a backend chosen by name. A caller's error raises, naming
the argument: a backend that is not installed
(:class:`~uvms_opt.exceptions.SolverNotAvailable`, naming those that are), a
problem or warm start of inconsistent shapes or types, options the backend
does not take (:func:`check_problem`). A solve that fails or finds the
problem infeasible is *reported* in the :class:`QPResult` (``status``), never
raised and never silently replaced; so is data no solver can be trusted with
(NaN, an infinite or huge matrix entry, data that are not real numbers, a P
not symmetric positive semidefinite: ``"invalid input: <argument>: …"``,
:mod:`.checks`). ``"optimal"`` always means a finite x within
``tolerance`` of every constraint.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers

from ..exceptions import ArgumentTypeError, DimensionError, ParameterError, SolverNotAvailable
from .checks import (
    INVALID_INPUT,
    MAX_ENTRY,
    as_float64,
    check_convex,
    check_dtypes,
    check_finite,
    dense_violation,
    entry_status,
)

__all__ = [
    "DEFAULT_BACKEND",
    "INVALID_INPUT",
    "MAX_ENTRY",
    "QPResult",
    "available_backends",
    "check_backend",
    "check_finite",
    "check_problem",
    "entry_status",
    "solve",
]

DEFAULT_BACKEND = "daqp"
"""The default backend: exact (active set, 1e-14) and the fastest on the library's
small dense problems (``docs/benchmarks.md``, ``benchmarks/bench_qp.py``)."""

#: Install hints for the backends the library knows.
_HINTS = {
    "daqp": "pip install daqp",
    "osqp": "pip install osqp",
    "proxqp": "pip install proxsuite",
    "quadprog": "pip install 'uvms-opt[backends]' (quadprog, GPL-2+)",
    "clarabel": "pip install 'uvms-opt[backends]'",
    "piqp": "pip install piqp",
    "highs": "pip install 'uvms-opt[backends]'",
}

# Backend options that make the backends agree to their tolerances (docs/benchmarks.md).
# proxqp keeps proxsuite's default of 10 000 iterations: 1000 left the 21 178 recorded QPs
# unchanged but made a strict HQP level QP of tests/test_hqp.py infeasible (docs/reliability.md,
# "proxqp's iteration limit"); an infeasible 1-variable problem then takes ≈ 17 s.
_OPTIONS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": True, "max_iter": 20000},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    "piqp": {"eps_abs": 1e-9, "eps_rel": 1e-9},
}


def available_backends() -> tuple[str, ...]:
    """The QP backends installed here (qpsolvers' names)."""
    return tuple(qpsolvers.available_solvers)


def check_backend(name: str) -> str:
    """``name`` if installed, else :class:`SolverNotAvailable` naming the installed ones."""
    installed = available_backends()
    if name not in installed:
        hint = _HINTS.get(name)
        extra = f" ({hint})" if hint else ""
        raise SolverNotAvailable(
            "backend", f"{name!r} is not installed{extra}; installed: {', '.join(installed)}"
        )
    return name


@dataclass(frozen=True, eq=False)
class QPResult:
    """The outcome of one QP solve.

    Attributes
    ----------
    x
        The solution (n,), or None when none was found.
    status
        ``"optimal"`` (x finite and within ``tolerance`` of every
        constraint), ``"infeasible"`` (the backend found none, or the
        returned point violates the constraints beyond ``tolerance``),
        ``"invalid input: <argument>: <reason>"`` (not solved: NaN, an
        infinite or a huge entry where none is accepted, :func:`~.checks.check_finite`), or
        ``"failed: <reason>"`` (the backend failed or returned a non-finite x).
    backend
        The backend's name.
    solve_time
        Wall time of the call [s].
    violation
        Largest constraint violation of x (0 for none; inf when a residual is
        NaN), in the units of the constraints; 0 when x is None.
    """

    x: np.ndarray | None
    status: str
    backend: str
    solve_time: float
    violation: float = 0.0

    @property
    def found(self) -> bool:
        """True if an optimal solution was returned."""
        return self.status == "optimal"


def _shape(value: Any, name: str) -> tuple[int, ...]:
    """The shape of an array argument (dense or scipy sparse), or a type error naming it."""
    shape = getattr(value, "shape", None)
    if not isinstance(shape, tuple):
        raise ArgumentTypeError(
            name, f"expected a numpy array or scipy sparse matrix, got {type(value).__name__}"
        )
    return shape


def _check_pair(problem: qpsolvers.Problem, matrix: str, vector: str, n: int) -> None:
    """``problem.<matrix>`` (k, n) and ``problem.<vector>`` (k,), both given or neither."""
    a, b = getattr(problem, matrix), getattr(problem, vector)
    if (a is None) != (b is None):
        given, missing = (matrix, vector) if b is None else (vector, matrix)
        raise ParameterError(f"problem.{missing}", f"missing while problem.{given} is given")
    if a is None:
        return
    shape_a = _shape(a, f"problem.{matrix}")
    if len(shape_a) != 2 or shape_a[1] != n:
        raise DimensionError(f"problem.{matrix}", (shape_a[0] if shape_a else 0, n), shape_a)
    shape_b = _shape(b, f"problem.{vector}")
    if shape_b != (shape_a[0],):
        raise DimensionError(f"problem.{vector}", (shape_a[0],), shape_b)


def check_problem(
    problem: qpsolvers.Problem,
    initvals: np.ndarray | None = None,
    tolerance: float = 1e-6,
    options: Mapping[str, Any] | None = None,
) -> int:
    """Check the arguments of :func:`solve`; the number of variables n.

    Parameters
    ----------
    problem
        A :class:`qpsolvers.Problem`: P (n, n), q (n,), G (m, n) with h (m,),
        A (p, n) with b (p,), lb and ub (n,), each pair given together.
    initvals
        None or a warm start (n,).
    tolerance
        Finite and > 0.
    options
        None or a mapping of backend options.

    Raises
    ------
    ArgumentTypeError
        ``problem`` is not a :class:`qpsolvers.Problem`, an array field is not
        an array, ``options`` is not a mapping (a :class:`TypeError`).
    DimensionError
        A field or ``initvals`` of the wrong shape (the field is named, e.g.
        ``problem.G``).
    ParameterError
        Half of a pair given, or ``tolerance`` not finite and > 0.
    """
    if not isinstance(problem, qpsolvers.Problem):
        raise ArgumentTypeError(
            "problem", f"expected a qpsolvers.Problem, got {type(problem).__name__}"
        )
    shape_q = _shape(problem.q, "problem.q")
    if len(shape_q) != 1:
        raise DimensionError("problem.q", (shape_q[0] if shape_q else 0,), shape_q)
    n = shape_q[0]
    shape_p = _shape(problem.P, "problem.P")
    if shape_p != (n, n):
        raise DimensionError("problem.P", (n, n), shape_p)
    _check_pair(problem, "G", "h", n)
    _check_pair(problem, "A", "b", n)
    for name in ("lb", "ub"):
        value = getattr(problem, name)
        if value is not None and _shape(value, f"problem.{name}") != (n,):
            raise DimensionError(f"problem.{name}", (n,), _shape(value, f"problem.{name}"))
    if initvals is not None and _shape(initvals, "initvals") != (n,):
        raise DimensionError("initvals", (n,), _shape(initvals, "initvals"))
    if isinstance(tolerance, bool) or not isinstance(tolerance, int | float):
        raise ArgumentTypeError("tolerance", f"expected a number > 0, got {tolerance!r}")
    if not (math.isfinite(tolerance) and tolerance > 0.0):
        raise ParameterError("tolerance", f"must be finite and > 0, got {tolerance}")
    if options is not None and not isinstance(options, Mapping):
        raise ArgumentTypeError(
            "options", f"expected a mapping of backend options, got {type(options).__name__}"
        )
    return n


def _excess(r: Any) -> float:
    """The largest entry of ``r`` and 0; inf if any entry is NaN (a NaN residual is no bound)."""
    v = float(np.max(r, initial=0.0))
    return math.inf if math.isnan(v) else v


def _violation(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    """Largest violation of the problem's constraints at x; inf if a residual is NaN."""
    G, A = problem.G, problem.A
    if isinstance(G, np.ndarray | None) and isinstance(A, np.ndarray | None):
        try:  # dense: one compiled pass
            return float(dense_violation(
                x, _NONE_2 if G is None else G, _NONE_1 if problem.h is None else problem.h,
                _NONE_2 if A is None else A, _NONE_1 if problem.b is None else problem.b,
                _NONE_1 if problem.lb is None else problem.lb,
                _NONE_1 if problem.ub is None else problem.ub,
            ))  # fmt: skip
        except Exception:  # arrays the compiled pass does not take (dtype, dimensions)
            pass
    v = 0.0
    if problem.G is not None and problem.h is not None:
        v = max(v, _excess(problem.G @ x - problem.h))
    if problem.A is not None and problem.b is not None:
        v = max(v, _excess(np.abs(problem.A @ x - problem.b)))
    if problem.lb is not None:
        v = max(v, _excess(problem.lb - x))
    if problem.ub is not None:
        v = max(v, _excess(x - problem.ub))
    return v


_NONE_1 = np.zeros(0)
_NONE_2 = np.zeros((0, 0))


def solve(
    problem: qpsolvers.Problem,
    backend: str = DEFAULT_BACKEND,
    initvals: np.ndarray | None = None,
    tolerance: float = 1e-6,
    options: dict[str, Any] | None = None,
) -> QPResult:
    """Solve ``problem`` with ``backend``; the solver's failures are in the result's ``status``.

    Parameters
    ----------
    problem
        The QP ``min ½xᵀPx + qᵀx`` s.t. ``Gx ≤ h``, ``Ax = b``, ``lb ≤ x ≤ ub``.
    backend
        An installed backend (:func:`available_backends`).
    initvals
        Warm start (n,), passed to backends that take one.
    tolerance
        Largest constraint violation accepted in a returned point (absolute,
        in the constraints' units).
    options
        Backend options, over the library's defaults for that backend.

    Returns
    -------
    QPResult
        ``"optimal"`` only for a finite x within ``tolerance`` of every
        constraint; data with NaN (or an infinite or huge entry where none is
        accepted) is not handed to the backend: ``"invalid input: …"``
        (:func:`~.checks.check_finite`); so is data that are not real numbers
        (bool, complex, object, str: :func:`~.checks.check_dtypes`) and a P
        not symmetric positive semidefinite (:func:`~.checks.check_convex`).
        Int data are solved as float64. A problem of n = 0 variables is
        answered without the backend, the same for every backend: x = [] is
        ``optimal`` when it satisfies the constraints (h ≥ −tolerance,
        |b| ≤ tolerance), else the status is ``infeasible``.

    Raises
    ------
    SolverNotAvailable
        ``backend`` is not installed.
    ArgumentTypeError, DimensionError, ParameterError
        The caller's error (:func:`check_problem`), or ``options`` that the
        backend does not take (``options``).
    """
    check_backend(backend)
    check_problem(problem, initvals, tolerance, options)
    t0 = time.perf_counter()
    invalid = check_dtypes(problem, initvals)
    if invalid is None:
        problem, initvals = as_float64(problem, initvals)
        invalid = check_finite(problem, initvals) or check_convex(problem.P)
    if invalid is not None:
        return QPResult(None, invalid, backend, _elapsed(t0))
    if problem.q.shape[0] == 0:  # no variable: the backends disagree (or raise), so answered here
        return _empty_problem(problem, backend, tolerance, t0)
    opts = {**_OPTIONS.get(backend, {}), **(options or {})}
    try:
        sol = qpsolvers.solve_problem(problem, solver=backend, initvals=initvals, **opts)
    except TypeError as exc:
        # The problem and the warm start are checked above: a TypeError is the backend
        # refusing an option (an unknown keyword, a value of the wrong type).
        if options:
            raise ArgumentTypeError(
                "options", f"backend {backend!r} does not take {dict(options)!r}: {_line(exc)}"
            ) from exc
        return QPResult(None, f"failed: TypeError: {_line(exc)}", backend, _elapsed(t0))
    except Exception as exc:  # a backend's failure is a reported outcome, not an exception
        return QPResult(None, f"failed: {type(exc).__name__}: {_line(exc)}", backend,
                        _elapsed(t0))  # fmt: skip
    elapsed = _elapsed(t0)
    x = sol.x
    if not sol.found or x is None:
        return QPResult(None, "infeasible", backend, elapsed)
    if not np.all(np.isfinite(x)):
        return QPResult(None, f"failed: {backend} returned a non-finite x", backend, elapsed)
    viol = _violation(problem, x)
    if not viol <= tolerance:
        return QPResult(x, "infeasible", backend, elapsed, viol)
    return QPResult(x, "optimal", backend, elapsed, viol)


def _empty_problem(
    problem: qpsolvers.Problem, backend: str, tolerance: float, t0: float
) -> QPResult:
    """A problem of n = 0 variables: x = [] is its only point, feasible iff 0 ≤ h and b = 0."""
    x = np.zeros(0)
    viol = _violation(problem, x)
    return QPResult(x if viol <= tolerance else None,
                    "optimal" if viol <= tolerance else "infeasible", backend,
                    _elapsed(t0), viol if viol <= tolerance else 0.0)  # fmt: skip


def _line(exc: BaseException) -> str:
    """The first line of an exception's message (statuses and errors are one line)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _elapsed(t0: float) -> float:
    return time.perf_counter() - t0
