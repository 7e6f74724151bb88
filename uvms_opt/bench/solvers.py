"""Solve a recorded problem set with every installed QP backend and compare them.

Each problem (:mod:`.problems`) is solved by every backend of
:func:`uvms_opt.qp.available_backends` through ``qpsolvers.solve_problem``
with the library's options for that backend (``uvms_opt.qp.solve._OPTIONS``),
*cold* (no initial guess) and, for the backends that take one through
qpsolvers (:data:`WARM`), *warm* (``initvals`` = the solution of the previous
problem of the same origin when it has the same size). Two more rows:
``daqp-native`` (:func:`uvms_opt.qp.daqp_native.solve_daqp`, the planner's
default path; problems without equalities) and ``cvxpy-clarabel`` (the
problem modelled in cvxpy and solved by CLARABEL, a modelling cross-check).

**Metrics per problem.** ``wall`` [s]: the whole Python call;
``own`` [s]: the backend's own solve time where qpsolvers exposes it in
``Solution.extras`` (clarabel, osqp, proxqp, scs; cvxpy's ``solve_time``), NaN
otherwise (daqp, quadprog, highs); ``primal`` and ``gap``: qpsolvers'
``Solution.primal_residual()`` and ``duality_gap()`` (NaN where the backend
returns no multipliers, e.g. cvxpy here); ``error``: ``‖x − x_ref‖_∞``.

**Reference.** quadprog (Goldfarb–Idnani dual active set, dense, exact to
rounding on these well-conditioned problems; a code independent of the default
daqp), or daqp where quadprog is not installed (it is an optional, GPL extra;
the reference is then exact but not independent of the default), or, where
both fail, clarabel at 1e-12 tolerances (which stops up to ~1e-6 off along the
nearly flat directions of the HQP's level QPs). An active-set
method ends on the exact KKT point of its final working set, whereas an
interior-point method stops at a tolerance; both references are reported in
``reference`` per problem.

A backend that raises, returns nothing, or returns a non-finite point is
recorded as failed for that problem (its message kept), never raised.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import qpsolvers

from ..qp.daqp_native import solve_daqp
from ..qp.solve import _OPTIONS, available_backends
from .problems import QPRecord

__all__ = [
    "WARM",
    "BackendSummary",
    "Outcome",
    "fastest_accurate",
    "reference_solution",
    "solve_set",
    "summarize",
]

WARM = frozenset({"daqp", "osqp", "proxqp", "scs"})
"""Backends that use ``initvals`` through qpsolvers (highs warns, clarabel and
quadprog ignore it)."""

_OK_TOL = 1e-6  # largest constraint violation and distance to the reference for "success"
#: Time limits [s] so that a backend stuck on a problem is recorded as failed, not waited
#: for: HiGHS 1.16 ran without end on some HQP level-1 problems (``time_limit`` stops it).
_LIMITS: dict[str, dict[str, Any]] = {
    "highs": {"time_limit": 0.02},
    "osqp": {"time_limit": 0.05},
    "scs": {"time_limit_secs": 0.05},
}
_REF_OPTIONS: dict[str, Any] = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


@dataclass(frozen=True)
class Outcome:
    """One backend on one problem.

    Attributes
    ----------
    backend
        Row name (``"osqp"``, ``"osqp warm"``, ``"daqp-native"``, ``"cvxpy-clarabel"``).
    problem
        Problem name.
    found
        The backend returned a finite point.
    wall, own
        Wall time of the call and the backend's own time [s] (own: NaN if unknown).
    primal, gap, error
        Primal residual, duality gap, ``‖x − x_ref‖_∞`` (NaN if unknown).
    message
        Failure message ("" if none).
    """

    backend: str
    problem: str
    found: bool
    wall: float
    own: float = math.nan
    primal: float = math.nan
    gap: float = math.nan
    error: float = math.nan
    message: str = ""
    scale: float = 1.0

    @property
    def success(self) -> bool:
        """Found, feasible and within ``1e-6 · scale`` of the reference.

        ``scale = 1 + ‖x_ref‖_∞`` (velocities of order 1 m/s, thrusts of tens of N).
        """
        return (
            self.found
            and (math.isnan(self.primal) or self.primal <= _OK_TOL * self.scale)
            and (math.isnan(self.error) or self.error <= _OK_TOL * self.scale)
        )


@dataclass
class BackendSummary:
    """Aggregates of one backend row over a problem set (times in µs)."""

    backend: str
    problems: int = 0
    success_rate: float = math.nan
    failures: int = 0
    wall_median_us: float = math.nan
    wall_p99_us: float = math.nan
    own_median_us: float = math.nan
    own_p99_us: float = math.nan
    primal_max: float = math.nan
    gap_max: float = math.nan
    error_median: float = math.nan
    error_max: float = math.nan
    messages: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (NaN as None)."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
        return out


def _own_time(backend: str, extras: dict[str, Any]) -> float:
    """The backend's own solve time [s] from ``Solution.extras`` (NaN if none)."""
    try:
        if backend == "clarabel":  # [s]
            return float(extras["solve_time"])
        if backend == "osqp":
            info = extras["info"]
            return float(info.setup_time + info.solve_time)
        if backend == "proxqp":
            info = extras["info"]
            own = float(info.setup_time + info.solve_time) * 1e-6  # proxsuite: µs
            return own if own > 0.0 else math.nan  # 0 unless compute_timings
        if backend == "scs":
            return float(extras["setup_time"] + extras["solve_time"]) * 1e-3  # scs: ms
    except (KeyError, AttributeError, TypeError, ValueError):
        pass
    return math.nan


def _quiet() -> contextlib.ExitStack:
    """Backends' warnings and banners (HiGHS prints one) silenced."""
    stack = contextlib.ExitStack()
    stack.enter_context(warnings.catch_warnings())
    warnings.simplefilter("ignore")
    stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
    return stack


def _metric(fn: Callable[[], float | None]) -> float:
    try:
        value = fn()
        v = math.nan if value is None else float(value)
    except Exception:
        return math.nan
    return v if math.isfinite(v) else math.nan


def reference_solution(rec: QPRecord) -> tuple[np.ndarray | None, str]:
    """The reference point of ``rec`` and which solver gave it (module docstring)."""
    installed = available_backends()
    candidates: tuple[tuple[str, dict[str, Any]], ...] = (
        ("quadprog", {}), ("daqp", {}), ("clarabel", _REF_OPTIONS),
    )  # fmt: skip
    for backend, opts in candidates:
        if backend not in installed:
            continue
        try:
            with _quiet():
                sol = qpsolvers.solve_problem(rec.problem(), solver=backend, **opts)
        except Exception:
            continue
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            return np.asarray(sol.x), backend
    return None, "none"


def _qpsolvers_outcome(
    rec: QPRecord, backend: str, row: str, initvals: np.ndarray | None, ref: np.ndarray | None
) -> tuple[Outcome, np.ndarray | None]:
    problem = rec.problem()
    opts = {**_OPTIONS.get(backend, {}), **_LIMITS.get(backend, {})}
    t0 = time.perf_counter()
    try:
        with _quiet():
            sol = qpsolvers.solve_problem(problem, solver=backend, initvals=initvals, **opts)
    except Exception as exc:  # a backend's failure is recorded, never raised
        return Outcome(row, rec.name, False, time.perf_counter() - t0,
                       message=f"{type(exc).__name__}: {exc}"[:200]), None  # fmt: skip
    wall = time.perf_counter() - t0
    x = sol.x
    if not sol.found or x is None or not np.all(np.isfinite(x)):
        return Outcome(row, rec.name, False, wall, _own_time(backend, sol.extras),
                       message="not found"), None  # fmt: skip
    err = float(np.max(np.abs(x - ref))) if ref is not None else math.nan
    return Outcome(
        row, rec.name, True, wall, _own_time(backend, sol.extras),
        _metric(sol.primal_residual), _metric(sol.duality_gap), err,
    ), np.asarray(x)  # fmt: skip


def _native_outcome(rec: QPRecord, ref: np.ndarray | None) -> Outcome | None:
    if "A" in rec.arrays:
        return None
    problem = rec.problem()
    t0 = time.perf_counter()
    try:
        res = solve_daqp(problem)
    except Exception as exc:
        return Outcome("daqp-native", rec.name, False, time.perf_counter() - t0,
                       message=f"{type(exc).__name__}: {exc}"[:200])  # fmt: skip
    wall = time.perf_counter() - t0
    if res.x is None or not res.found:
        return Outcome("daqp-native", rec.name, False, wall, message=res.status)
    err = float(np.max(np.abs(res.x - ref))) if ref is not None else math.nan
    return Outcome("daqp-native", rec.name, True, wall, primal=res.violation, error=err)


def _cvxpy_outcome(rec: QPRecord, ref: np.ndarray | None) -> Outcome:
    t0 = time.perf_counter()
    try:
        import cvxpy as cp

        a = rec.arrays
        x = cp.Variable(rec.n)
        P = 0.5 * (a["P"] + a["P"].T)
        cons = []
        if "G" in a:
            cons.append(a["G"] @ x <= a["h"])
        if "A" in a:
            cons.append(a["A"] @ x == a["b"])
        for key, sign in (("lb", 1.0), ("ub", -1.0)):
            if key in a:
                fin = np.isfinite(a[key])
                if fin.any():
                    idx = np.flatnonzero(fin)
                    cons.append(sign * (x[idx] - a[key][idx]) >= 0)
        objective = cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(P)) + a["q"] @ x)
        prob = cp.Problem(objective, cons)
        t0 = time.perf_counter()
        with _quiet():
            prob.solve(solver=cp.CLARABEL)
        wall = time.perf_counter() - t0
    except Exception as exc:
        return Outcome("cvxpy-clarabel", rec.name, False, time.perf_counter() - t0,
                       message=f"{type(exc).__name__}: {exc}"[:200])  # fmt: skip
    val = x.value
    if val is None or not np.all(np.isfinite(val)):
        return Outcome("cvxpy-clarabel", rec.name, False, wall, message=str(prob.status))
    own = _metric(lambda: prob.solver_stats.solve_time)
    primal = _viol(rec, np.asarray(val))
    err = float(np.max(np.abs(val - ref))) if ref is not None else math.nan
    return Outcome("cvxpy-clarabel", rec.name, True, wall, own, primal, math.nan, err)


def _viol(rec: QPRecord, x: np.ndarray) -> float:
    a = rec.arrays
    v = 0.0
    if "G" in a:
        v = max(v, float(np.max(a["G"] @ x - a["h"], initial=0.0)))
    if "A" in a:
        v = max(v, float(np.max(np.abs(a["A"] @ x - a["b"]), initial=0.0)))
    if "lb" in a:
        v = max(v, float(np.max(a["lb"] - x, initial=0.0)))
    if "ub" in a:
        v = max(v, float(np.max(x - a["ub"], initial=0.0)))
    return v


def solve_set(
    records: Sequence[QPRecord],
    backends: Sequence[str] | None = None,
    warm: bool = True,
    cvxpy: bool = True,
    native: bool = True,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[Outcome], dict[str, str]]:
    """Solve every problem with every backend; (outcomes, reference solver per problem).

    Parameters
    ----------
    records
        The problem set.
    backends
        qpsolvers names (default: every installed one).
    warm
        Also the warm-started rows for the :data:`WARM` backends.
    cvxpy, native
        Also the ``cvxpy-clarabel`` and ``daqp-native`` rows.
    progress
        Receives a line per backend row.
    """
    names = list(available_backends() if backends is None else backends)
    outcomes: list[Outcome] = []
    refs: dict[str, str] = {}
    with _quiet():
        ref_of: dict[str, np.ndarray | None] = {}
        scale: dict[str, float] = {}
        for rec in records:
            ref, refs[rec.name] = reference_solution(rec)
            ref_of[rec.name] = ref
            scale[rec.name] = 1.0 + (float(np.max(np.abs(ref))) if ref is not None else 0.0)
        # Backend by backend over the whole set, as in a loop (caches warm for it).
        runs: list[tuple[str, Callable[[QPRecord], Outcome | None]]] = []
        for backend in names:
            runs.append((backend, _cold_runner(backend, ref_of)))
            if warm and backend in WARM:
                runs.append((f"{backend} warm", _warm_runner(backend, ref_of)))
        if native and "daqp" in names:
            runs.append(("daqp-native", lambda r: _native_outcome(r, ref_of[r.name])))
        if cvxpy:
            runs.append(("cvxpy-clarabel", lambda r: _cvxpy_outcome(r, ref_of[r.name])))
        for j, (label, fn) in enumerate(runs):
            if progress is not None:
                with contextlib.redirect_stdout(sys.__stdout__):
                    progress(f"  [{j + 1}/{len(runs)}] {label}: {len(records)} problems")
            if records:
                fn(records[0])  # untimed: imports, first-call set-up
            for rec in records:
                out = fn(rec)
                if out is not None:
                    outcomes.append(replace(out, scale=scale[rec.name]))
    return outcomes, refs


def _cold_runner(
    backend: str, ref_of: dict[str, np.ndarray | None]
) -> Callable[[QPRecord], Outcome]:
    """Solve without an initial guess."""

    def run(rec: QPRecord) -> Outcome:
        return _qpsolvers_outcome(rec, backend, backend, None, ref_of[rec.name])[0]

    return run


def _warm_runner(
    backend: str, ref_of: dict[str, np.ndarray | None]
) -> Callable[[QPRecord], Outcome]:
    """Solve with ``initvals`` = the last solution of the same origin (same size), if any."""
    previous: dict[str, np.ndarray] = {}

    def run(rec: QPRecord) -> Outcome:
        init = previous.get(rec.origin)
        if init is not None and init.shape != (rec.n,):
            init = None
        out, x = _qpsolvers_outcome(rec, backend, f"{backend} warm", init, ref_of[rec.name])
        if x is not None:
            previous[rec.origin] = x
        else:
            previous.pop(rec.origin, None)
        return out

    return run


def _pct(a: np.ndarray, p: float) -> float:
    return float(np.percentile(a, p)) if a.size else math.nan


def _nanmax(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else math.nan


def summarize(outcomes: Sequence[Outcome]) -> list[BackendSummary]:
    """One :class:`BackendSummary` per backend row, in first-seen order.

    Times are over the problems the row solved; residuals and errors over the
    points it returned.
    """
    rows: dict[str, list[Outcome]] = {}
    for o in outcomes:
        rows.setdefault(o.backend, []).append(o)
    out = []
    for name, items in rows.items():
        ok = [o for o in items if o.found]
        wall = np.array([o.wall for o in ok]) * 1e6
        own = np.array([o.own for o in ok if math.isfinite(o.own)]) * 1e6
        err = np.array([o.error for o in ok])
        msgs = sorted({o.message for o in items if o.message})
        out.append(
            BackendSummary(
                backend=name,
                problems=len(items),
                success_rate=sum(o.success for o in items) / len(items),
                failures=len(items) - len(ok),
                wall_median_us=_pct(wall, 50),
                wall_p99_us=_pct(wall, 99),
                own_median_us=_pct(own, 50),
                own_p99_us=_pct(own, 99),
                primal_max=_nanmax(np.array([o.primal for o in ok])),
                gap_max=_nanmax(np.array([abs(o.gap) for o in ok])),
                error_median=float(np.nanmedian(err)) if np.isfinite(err).any() else math.nan,
                error_max=_nanmax(err),
                messages=msgs[:5],
            )
        )
    return out


def fastest_accurate(summaries: Sequence[BackendSummary]) -> str | None:
    """The row with the lowest median wall time among those that succeeded on every problem.

    Success (:attr:`Outcome.success`): a point within ``1e-6 (1 + ‖x_ref‖_∞)`` of
    the reference and as feasible; None if no row succeeded everywhere.
    """
    good = [s for s in summaries if s.success_rate == 1.0]
    if not good:
        return None
    return min(good, key=lambda s: s.wall_median_us).backend
