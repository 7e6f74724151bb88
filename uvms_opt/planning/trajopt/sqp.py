r"""The SQP: sparse QP steps, an l1 merit function, corrections and a proximal step control.

From x_k, the QP of :meth:`~.problem.TrajoptProblem.subproblem` gives the
step d and multipliers (λ on the inequality rows, y on the equalities). The
iterate is accepted as a KKT point (``optimal``) when

    ‖∇f + Lᵀλ + Aᵀy‖_∞ ≤ kkt_tolerance · max(1, ‖∇f‖_∞)   and   every row within
    feasibility_tolerance of its bounds

(λ from the QP at x_k: the first-order conditions of the problem linearized at
x_k). Otherwise a step must satisfy Armijo's condition on the l1 merit function

    φ_μ(x) = f(x) + μ v(x),   v = Σ excess of the scaled inequality rows,

    φ_μ(x + s) ≤ φ_μ(x) + 10⁻⁴ (∇fᵀd − μ v(x))

(the linear equalities are kept exactly by every step), μ raised to
1.5 ‖λ‖_∞ + 1 whenever the multipliers exceed it (so d is a descent direction
of φ_μ). Tried in turn: s = d; up to three second-order corrections (the rows
re-linearized at x + d, same P and q); the QP again with its proximal weight ρ
×4 (up to 8 times); d backtracked by halves. ρ then follows the ratio of the
actual to the predicted merit decrease (÷4 above 0.75, ×4 below 0.25). Each
accepted iteration lowers φ_μ at the μ it used (:class:`IterationRecord` keeps
both values). It stops with ``max_iterations``, with ``infeasible`` when a QP
subproblem has no solution (the rows of least slack named), with
``line_search_failed`` or ``qp_failed`` — never a silent success.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from .problem import Evaluation, QPSubproblem, TrajoptProblem
from .settings import resolve_backend

__all__ = [
    "BACKEND_OPTIONS",
    "STATUSES",
    "IterationRecord",
    "QPOutcome",
    "SQPResult",
    "solve_qp",
    "solve_sqp",
]

STATUSES = ("optimal", "max_iterations", "infeasible", "line_search_failed", "qp_failed")
"""The SQP's outcomes; only ``optimal`` is a KKT point within the tolerances."""

BACKEND_OPTIONS: dict[str, dict[str, Any]] = {
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    "osqp": {"eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": True, "max_iter": 20000},
    "piqp": {"eps_abs": 1e-9, "eps_rel": 1e-9},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "max_iter": 2000},
    "highs": {},
}
"""The accuracy each backend is asked for (docs/trajopt.md, "Backends")."""

_ARMIJO = 1e-4
_MIN_STEP = 2.0**-12
_SOC_STEPS = 3  # second-order corrections tried before the backtracking
_MAX_PROXIMAL = 1e10
_INITIAL_PROXIMAL = 1e3
_ATTEMPTS = 8  # proximal increases tried in one iteration before backtracking


@dataclass(frozen=True)
class QPOutcome:
    """One QP subproblem's solution.

    Attributes
    ----------
    status
        ``"optimal"`` (a solution whose KKT residuals are within 1e-5 of
        the problem's scale), ``"inaccurate"``, ``"infeasible"`` or ``"failed"``.
    d
        The step (n_x,) (zeros unless solved).
    z, y
        Multipliers of ``G d ≤ h`` (≥ 0) and of ``A d = b``.
    solve_time
        Wall time of the backend call [s].
    iterations
        The backend's iteration count, or -1 where it does not report one.
    kkt
        :meth:`~.problem.QPSubproblem.kkt_residuals` of the solution.
    """

    status: str
    d: np.ndarray
    z: np.ndarray
    y: np.ndarray
    solve_time: float
    iterations: int
    kkt: dict[str, float]


@dataclass(frozen=True)
class IterationRecord:
    """One SQP iteration (JSON-ready through :meth:`as_dict`).

    Attributes
    ----------
    iteration
        k (0 first).
    objective, energy
        f and its energy term ``w_E Σ w_i ‖F_i‖²`` [N²·s] at the accepted iterate.
    violation, max_violation
        v (l1) and the largest scaled excess at the accepted iterate.
    merit_before, merit
        φ_μ at x_k and at x_{k+1}, same μ.
    penalty
        μ of the iteration.
    step
        α accepted (0 when none was).
    step_norm
        ‖α d‖_∞.
    kkt_stationarity
        The relative stationarity at x_k with the QP's multipliers.
    qp_status, qp_iterations, qp_time
        The QP's outcome, its iterations and wall time [s].
    proximal
        ρ after the iteration (the step-length control, module docstring).
    """

    iteration: int
    objective: float
    energy: float
    violation: float
    max_violation: float
    merit_before: float
    merit: float
    penalty: float
    step: float
    step_norm: float
    kkt_stationarity: float
    qp_status: str
    qp_iterations: int
    qp_time: float
    proximal: float = float("nan")

    def as_dict(self) -> dict[str, Any]:
        """The record as a dict."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class SQPResult:
    """The outcome of :func:`solve_sqp`.

    Attributes
    ----------
    status
        One of :data:`STATUSES`.
    message
        Why it stopped, with the last KKT and feasibility numbers.
    x
        The last accepted iterate.
    evaluation
        The problem at x.
    iterations
        One :class:`IterationRecord` per iteration (the one that found the KKT
        point included, with step 0).
    kkt_stationarity
        The relative stationarity of the last QP.
    solve_time
        Wall time of the SQP [s].
    qp_time
        Of which in the QP backend [s].
    """

    status: str
    message: str
    x: np.ndarray
    evaluation: Evaluation
    iterations: tuple[IterationRecord, ...]
    kkt_stationarity: float
    solve_time: float
    qp_time: float

    @property
    def optimal(self) -> bool:
        """True if x is a KKT point within the tolerances."""
        return self.status == "optimal"


_PIQP_KEPT: list[tuple[Any, ...]] = []
"""The last PIQP solver and what it was set up with, ``(P, q, L, A, b, rows, solver)``: the
objects themselves, held so that none is freed while kept, matched by identity."""


def _kept_piqp(qp: QPSubproblem) -> Any | None:
    """The kept PIQP solver if it was set up with ``qp``'s P, q, L, A, b and rows, else None."""
    if not _PIQP_KEPT:
        return None
    P, q, L, A, b, rows, solver = _PIQP_KEPT[0]
    same = P is qp.P and q is qp.q and L is qp.L and A is qp.A and b is qp.b
    return solver if same and np.array_equal(rows, qp.rows) else None


def _solve_piqp(qp: QPSubproblem) -> tuple[str, np.ndarray | None, np.ndarray, np.ndarray, int]:
    """PIQP called directly: the rows two-sided (``lower ≤ L d ≤ upper``), a banded factorization.

    The horizon's QP is banded (each point couples four control points), which
    PIQP's ``sparse_multistage`` factorization exploits; with the rows
    two-sided rather than qpsolvers' ``[L; −L]`` the KKT system has half the
    rows (docs/trajopt.md, "Backends", for the times). Returns (status, d or
    None, z on ``G = [L; −L]``, y, iterations); a factorization that fails is
    retried with ``sparse_ldlt``.
    """
    import piqp

    i = qp.row_index
    options = BACKEND_OPTIONS["piqp"]
    result, status = None, "failed"
    kept = _kept_piqp(qp)
    for kkt in ("sparse_multistage", "sparse_ldlt"):
        if kept is not None and kkt == "sparse_multistage":
            # the same P, q, L, A, b and rows as the last solve (a second-order correction
            # moves only the bounds): PIQP's update keeps the setup of its factorization
            solver = kept
            solver.update(h_l=qp.lower[i], h_u=qp.upper[i])
        else:
            solver = piqp.SparseSolver()
            solver.settings.eps_abs = options["eps_abs"]
            solver.settings.eps_rel = options["eps_rel"]
            solver.settings.kkt_solver = getattr(piqp.KKTSolver, kkt)
            solver.setup(qp.P, qp.q, qp.A, qp.b, qp.L[i].tocsc(), qp.lower[i], qp.upper[i])
        code = solver.solve()
        result = solver.result
        _PIQP_KEPT.clear()
        if kkt == "sparse_multistage":
            _PIQP_KEPT.append((qp.P, qp.q, qp.L, qp.A, qp.b, qp.rows.copy(), solver))
        if code == piqp.Status.PIQP_SOLVED:
            status = "solved"
            break
        if code in (piqp.Status.PIQP_PRIMAL_INFEASIBLE, piqp.Status.PIQP_DUAL_INFEASIBLE):
            status = "infeasible"
            break
    assert result is not None
    iterations = int(result.info.iter)
    if status != "solved":
        return status, None, np.zeros(qp.h.size), np.zeros(qp.b.size), iterations
    # copies: a kept solver's next solve may write over its result
    z = np.concatenate([np.array(result.z_u, float), np.array(result.z_l, float)])
    y = np.array(result.y, float) if qp.b.size else np.zeros(0)
    return status, np.array(result.x, float), z, y, iterations


def solve_qp(qp: QPSubproblem, backend: str) -> QPOutcome:
    """Solve ``qp`` with the qpsolvers ``backend`` (sparse), checked by its KKT residuals.

    PIQP is called directly (:func:`_solve_piqp`: the same solver, its rows
    two-sided, its banded factorization); every other backend through qpsolvers.
    """
    backend = resolve_backend(backend)
    n = qp.n_variables
    t0 = time.perf_counter()
    if backend == "piqp":
        try:
            found, x, z, y, iterations = _solve_piqp(qp)
        except Exception as exc:  # a backend that raises: a failed QP, reported
            return QPOutcome(f"failed: {type(exc).__name__}", np.zeros(n), np.zeros(qp.h.size),
                             np.zeros(qp.b.size), time.perf_counter() - t0, -1, {})  # fmt: skip
        elapsed = time.perf_counter() - t0
        if x is None or not np.all(np.isfinite(x)):
            status = "infeasible" if found == "infeasible" else "failed"
            return QPOutcome(status, np.zeros(n), np.zeros(qp.h.size), np.zeros(qp.b.size),
                             elapsed, iterations, {})  # fmt: skip
    else:
        problem = qpsolvers.Problem(qp.P, qp.q, qp.G, qp.h, qp.A, qp.b)
        try:
            with warnings.catch_warnings():  # the status is reported, not warned
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(problem, solver=backend,
                                              **BACKEND_OPTIONS.get(backend, {}))  # fmt: skip
        except Exception as exc:  # a backend that raises: a failed QP, reported
            return QPOutcome(f"failed: {type(exc).__name__}", np.zeros(n), np.zeros(qp.h.size),
                             np.zeros(qp.b.size), time.perf_counter() - t0, -1, {})  # fmt: skip
        elapsed = time.perf_counter() - t0
        iterations = _iterations(sol.extras)
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            status = "infeasible" if _says_infeasible(sol.extras) else "failed"
            return QPOutcome(status, np.zeros(n), np.zeros(qp.h.size), np.zeros(qp.b.size),
                             elapsed, iterations, {})  # fmt: skip
        x = np.asarray(sol.x, dtype=float)
        z = np.zeros(qp.h.size) if sol.z is None else np.asarray(sol.z, dtype=float)
        y = np.zeros(qp.b.size) if sol.y is None else np.asarray(sol.y, dtype=float)
    kkt = qp.kkt_residuals(x, z, y)
    scale = max(1.0, float(np.abs(qp.q).max(initial=0.0)), float(np.abs(qp.h).max(initial=0.0)))
    worst = max(kkt["stationarity"], kkt["primal_inequality"] * scale,
                kkt["primal_equality"] * scale, kkt["complementarity"])  # fmt: skip
    status = "optimal" if worst <= 1e-5 * scale else "inaccurate"
    return QPOutcome(status, x, z, y, elapsed, iterations, kkt)


def _iterations(extras: dict[str, Any]) -> int:
    info = extras.get("info") if isinstance(extras, dict) else None
    for key in ("iter", "iterations"):
        value = getattr(info, key, None)
        if value is not None:
            return int(value)
    value = extras.get("iterations") if isinstance(extras, dict) else None
    return int(value) if isinstance(value, (int, np.integer)) else -1


def _says_infeasible(extras: dict[str, Any]) -> bool:
    text = repr(extras).lower()
    return "infeasib" in text


def _least_slack_rows(qp: QPSubproblem, backend: str, count: int = 3) -> str:
    """The rows an elastic QP must relax most to admit a step (the named cause of infeasibility)."""
    backend = resolve_backend(backend)
    qp = qp.with_rows(np.isfinite(qp.lower) | np.isfinite(qp.upper))
    G0, h0 = qp.G, qp.h
    n, r = qp.n_variables, h0.size
    # min 1e-6 ½(‖d‖² + ‖s‖²) + 1ᵀs   s.t.  G d − s ≤ h, s ≥ 0, A d = b
    P = sp.block_diag([1e-6 * sp.eye(n), 1e-6 * sp.eye(r)], format="csc")
    q = np.r_[np.zeros(n), np.ones(r)]
    G = sp.vstack([sp.hstack([G0, -sp.eye(r)]), sp.hstack([sp.csr_matrix((r, n)), -sp.eye(r)])],
                  format="csc")  # fmt: skip
    h = np.r_[h0, np.zeros(r)]
    A = sp.hstack([qp.A, sp.csr_matrix((qp.b.size, r))], format="csc")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(qpsolvers.Problem(P, q, G, h, A, qp.b), solver=backend,
                                          **BACKEND_OPTIONS.get(backend, {}))  # fmt: skip
    except Exception:
        return "the elastic QP failed too"
    if not sol.found or sol.x is None:
        return "the elastic QP failed too (the equalities?)"
    slack = sol.x[n:]
    index = qp.row_index
    m = index.size
    per_row = slack[:m] + slack[m:]  # upper and lower sides of each labelled row
    order = np.argsort(per_row)[::-1][:count]
    named = [f"{qp.labels[index[i]]} (by {per_row[i]:.3g})" for i in order if per_row[i] > 1e-7]
    return ", ".join(named) if named else "no row needs relaxing (a numerical failure)"


def _solve_screened(
    qp: QPSubproblem, backend: str, tolerance: float, always: np.ndarray, screen: float
) -> tuple[QPSubproblem, QPOutcome]:
    """Solve ``qp`` carrying the rows near their bounds; add any row the step violates, re-solve.

    A row is carried if ``always`` says so or if it lies within ``screen`` of
    its half range from a bound at x; a row left out that the step takes
    beyond its bound by more than ``tolerance`` is added and the QP solved
    again (at most every row: the last solve is the whole QP).
    """
    half = 0.5 * (qp.upper - qp.lower)
    near = np.minimum(qp.upper, -qp.lower) < screen * half
    rows = always | near
    total_time = 0.0
    while True:
        sub = qp.with_rows(rows)
        out = solve_qp(sub, backend)
        total_time += out.solve_time
        if out.status not in ("optimal", "inaccurate"):
            break
        missed = (sub.excess(out.d) > tolerance) & ~rows
        if not missed.any():
            break
        rows = rows | missed
    return sub, replace(out, solve_time=total_time)


def _corrected_step(
    problem: TrajoptProblem,
    qp: QPSubproblem,
    ev: Evaluation,
    d: np.ndarray,
    mu: float,
    merit0: float,
    backend: str,
) -> tuple[Evaluation | None, np.ndarray, float]:
    """The step d, or its second-order corrections, if one satisfies Armijo's condition.

    A correction keeps P and q and moves the rows' bounds by what the rows at
    the trial point differ from their linearization (up to :data:`_SOC_STEPS`
    times). Returns (the accepted evaluation or None, its step, QP time [s]).
    """
    slope = min(float(qp.gradient @ d) - mu * ev.violation, 0.0)
    x = ev.x
    trial = problem.evaluate(x + d)
    if trial.objective + mu * trial.violation <= merit0 + _ARMIJO * slope:
        return trial, d, 0.0
    elapsed, step = 0.0, d
    best = trial.violation
    for _ in range(_SOC_STEPS):
        L_step = qp.L @ step
        shift = trial.rows - ev.rows - L_step
        soc = solve_qp(qp.with_bounds(qp.lower - shift, qp.upper - shift), backend)
        elapsed += soc.solve_time
        if soc.status not in ("optimal", "inaccurate"):
            break
        step = soc.d
        trial = problem.evaluate(x + step)
        if trial.objective + mu * trial.violation <= merit0 + _ARMIJO * slope:
            return trial, step, elapsed
        if not trial.violation < 0.5 * best:  # the corrections do not contract
            break
        best = trial.violation
    return None, d, elapsed


def solve_sqp(
    problem: TrajoptProblem,
    x0: np.ndarray,
    progress: Callable[[IterationRecord], None] | None = None,
) -> SQPResult:
    """Run the SQP of the module docstring from x0 with ``problem.settings``."""
    s = problem.settings
    t_start = time.perf_counter()
    x = np.asarray(x0, dtype=float).copy()
    records: list[IterationRecord] = []
    mu = 0.0
    qp_time = 0.0
    status, message = "max_iterations", ""
    stationarity = float("nan")
    always = problem.always_carried()
    rho = max(s.proximal_weight, _INITIAL_PROXIMAL)
    lam_prev: np.ndarray | None = None
    ev = problem.evaluate(x)
    for k in range(s.max_iterations):
        ev, full = problem.subproblem(x, rho, lam_prev)
        qp, out = _solve_screened(full, s.backend, s.feasibility_tolerance, always, s.screen)
        qp_time += out.solve_time
        if out.status not in ("optimal", "inaccurate"):
            rows = _least_slack_rows(full, s.backend)
            status = "infeasible" if out.status == "infeasible" or "(by" in rows else "qp_failed"
            message = (f"the QP subproblem of iteration {k} is {out.status}; "
                       f"rows of least slack: {rows}")  # fmt: skip
            records.append(_record(k, ev, ev, mu, 0.0, 0.0, stationarity, out))
            break
        lam = qp.row_multipliers(out.z)
        lam_prev = lam
        lam_inf = float(np.abs(lam).max(initial=0.0))  # the equalities are linear: kept exactly
        grad = qp.gradient
        gscale = max(1.0, float(np.abs(grad).max()))
        stationarity = float(np.abs(grad + full.L.T @ lam + qp.A.T @ out.y).max()) / gscale
        if stationarity <= s.kkt_tolerance and ev.max_violation <= s.feasibility_tolerance:
            status = "optimal"
            message = (f"KKT point after {k} iterations: stationarity {stationarity:.2e}, "
                       f"max violation {ev.max_violation:.2e}")  # fmt: skip
            records.append(_record(k, ev, ev, mu, 0.0, 0.0, stationarity, out))
            break
        if lam_inf > mu:
            mu = 1.5 * lam_inf + 1.0
        merit0 = ev.objective + mu * ev.violation
        accepted, alpha, step = None, 1.0, out.d
        for _attempt in range(_ATTEMPTS):
            trial, step, soc_time = _corrected_step(problem, qp, ev, out.d, mu, merit0, s.backend)
            qp_time += soc_time
            if trial is not None:
                accepted = trial
                predicted = -(grad @ out.d + 0.5 * out.d @ (qp.P @ out.d)) + mu * ev.violation
                ratio = (merit0 - (trial.objective + mu * trial.violation)) / max(predicted, 1e-300)
                if ratio > 0.75:
                    rho = max(s.proximal_weight, rho / 4.0)
                elif ratio < 0.25:
                    rho = min(_MAX_PROXIMAL, rho * 4.0)
                break
            rho = min(_MAX_PROXIMAL, rho * 4.0)  # a shorter step: the same QP, more proximal
            qp = qp.with_proximal(rho)
            retry = solve_qp(qp, s.backend)
            qp_time += retry.solve_time
            if retry.status not in ("optimal", "inaccurate"):
                break
            out = replace(retry, solve_time=out.solve_time + retry.solve_time)
        if accepted is None:  # the last direction, backtracked
            slope = float(grad @ out.d) - mu * ev.violation
            alpha = 0.5
            while alpha >= _MIN_STEP:
                trial = problem.evaluate(x + alpha * out.d)
                bound = merit0 + _ARMIJO * alpha * min(slope, 0.0)
                if trial.objective + mu * trial.violation <= bound:
                    accepted, step = trial, alpha * out.d
                    break
                alpha *= 0.5
        if accepted is None:
            status = "line_search_failed"
            message = (f"no step from the QP of iteration {k} lowers the merit function; "
                       f"stationarity {stationarity:.2e}, max violation "
                       f"{ev.max_violation:.2e}")  # fmt: skip
            records.append(_record(k, ev, ev, mu, 0.0, 0.0, stationarity, out, merit0))
            break
        rec = _record(k, ev, accepted, mu, alpha, float(np.abs(step).max()),
                      stationarity, out, merit0, rho)  # fmt: skip
        records.append(rec)
        if progress is not None:
            progress(rec)
        x = x + step
        ev = accepted
    else:
        message = (f"{s.max_iterations} iterations without a KKT point: stationarity "
                   f"{stationarity:.2e}, max violation {ev.max_violation:.2e}")  # fmt: skip
    if status == "max_iterations" and not message:
        message = f"stopped after {len(records)} iterations"
    return SQPResult(status, message, x, ev, tuple(records), stationarity,
                     time.perf_counter() - t_start, qp_time)  # fmt: skip


def _record(
    k: int,
    before: Evaluation,
    after: Evaluation,
    mu: float,
    alpha: float,
    step_norm: float,
    stationarity: float,
    out: QPOutcome,
    merit_before: float | None = None,
    proximal: float = float("nan"),
) -> IterationRecord:
    m0 = before.objective + mu * before.violation if merit_before is None else merit_before
    return IterationRecord(
        iteration=k, objective=after.objective, energy=after.energy,
        violation=after.violation, max_violation=after.max_violation, merit_before=m0,
        merit=after.objective + mu * after.violation, penalty=mu, step=alpha,
        step_norm=step_norm, kkt_stationarity=stationarity, qp_status=out.status,
        qp_iterations=out.iterations, qp_time=out.solve_time, proximal=proximal,
    )  # fmt: skip
