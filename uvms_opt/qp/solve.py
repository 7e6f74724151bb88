"""QP backends by name, through qpsolvers, with the outcome as a typed result.

Every QP of the library (the hierarchical planner's levels, the thruster
allocation) is built as a :class:`qpsolvers.Problem` apart from being solved
(so benchmarks and tests solve the very problems the library builds) and solved
by :func:`solve` with a backend chosen by name. A backend that is not installed
raises :class:`~uvms_opt.exceptions.SolverNotAvailable` naming those that are;
a solve that fails or finds the problem infeasible is *reported* in the
:class:`QPResult` (``status``), never raised and never silently replaced.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers

from ..exceptions import SolverNotAvailable

__all__ = ["DEFAULT_BACKEND", "QPResult", "available_backends", "check_backend", "solve"]

DEFAULT_BACKEND = "daqp"
"""The default backend: exact (active set, 1e-14) and the fastest on the library's
small dense problems on this machine kind (`../shared/QP_BACKENDS.md`,
``benchmarks/bench_qp.py``)."""

#: Install hints for the backends the library knows.
_HINTS = {
    "daqp": "pip install daqp",
    "osqp": "pip install osqp",
    "proxqp": "pip install proxsuite",
    "quadprog": "pip install 'uvms-opt[backends]' (quadprog, GPL-2+)",
    "clarabel": "pip install 'uvms-opt[backends]'",
    "piqp": "pip install 'uvms-opt[backends]'",
    "highs": "pip install 'uvms-opt[backends]'",
}

# Backend options that make the backends agree to their tolerances (SPEC §11).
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
        ``"optimal"``, ``"infeasible"`` (the backend found none, or the
        returned point violates the constraints beyond ``tolerance``), or
        ``"failed: <reason>"``.
    backend
        The backend's name.
    solve_time
        Wall time of the call [s].
    violation
        Largest constraint violation of x (0 for none), in the units of the
        constraints.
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


def _violation(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    v = 0.0
    if problem.G is not None and problem.h is not None:
        v = max(v, float(np.max(problem.G @ x - problem.h, initial=0.0)))
    if problem.A is not None and problem.b is not None:
        v = max(v, float(np.max(np.abs(problem.A @ x - problem.b), initial=0.0)))
    if problem.lb is not None:
        v = max(v, float(np.max(problem.lb - x, initial=0.0)))
    if problem.ub is not None:
        v = max(v, float(np.max(x - problem.ub, initial=0.0)))
    return v


def solve(
    problem: qpsolvers.Problem,
    backend: str = DEFAULT_BACKEND,
    initvals: np.ndarray | None = None,
    tolerance: float = 1e-6,
    options: dict[str, Any] | None = None,
) -> QPResult:
    """Solve ``problem`` with ``backend``; failures are in the result's ``status``.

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
    """
    check_backend(backend)
    t0 = time.perf_counter()
    opts = {**_OPTIONS.get(backend, {}), **(options or {})}
    try:
        sol = qpsolvers.solve_problem(problem, solver=backend, initvals=initvals, **opts)
    except Exception as exc:  # a backend's failure is a reported outcome, not an exception
        return QPResult(None, f"failed: {type(exc).__name__}: {exc}", backend, _elapsed(t0))
    elapsed = _elapsed(t0)
    x = sol.x
    if not sol.found or x is None or not np.all(np.isfinite(x)):
        return QPResult(None, "infeasible", backend, elapsed)
    viol = _violation(problem, x)
    if not viol <= tolerance:
        return QPResult(x, "infeasible", backend, elapsed, viol)
    return QPResult(x, "optimal", backend, elapsed, viol)


def _elapsed(t0: float) -> float:
    return time.perf_counter() - t0
