"""DAQP through its own API: the same :class:`qpsolvers.Problem`, less overhead.

Through qpsolvers a small dense QP costs about 14 µs with daqp, of which the
solver itself takes 3–5 µs (`../shared/QP_BACKENDS.md`); a strict hierarchy
solves two or three such problems per planning period, so the hierarchical
planner's default path calls ``daqp.solve`` directly on the problem it built.
:func:`solve_daqp` returns the same :class:`~.solve.QPResult` as
:func:`~.solve.solve` (``tests/test_hqp.py`` checks both agree). A reused
``daqp.Model`` was measured slower than ``daqp.solve`` on these sizes (6.7 µs
against 4.1 µs for 8 variables), and the problem sizes change between levels,
so none is kept.
"""

from __future__ import annotations

import time
from functools import lru_cache

import daqp
import numpy as np
import qpsolvers
from numba import njit

from .solve import QPResult

__all__ = ["solve_daqp"]

_INF = 1e30  # daqp's "no bound"
_EMPTY = np.zeros(0)
_PRIMAL_TOL = 1e-9  # daqp's default 1e-6 leaves the bounds' rows violated by up to 1e-6

_EXITFLAGS = {
    -1: "infeasible",
    -2: "failed: daqp: cycling detected",
    -3: "failed: daqp: unbounded",
    -4: "failed: daqp: iteration limit",
    -5: "failed: daqp: non-convex problem",
    -6: "failed: daqp: overdetermined initial active set",
}


@njit(cache=True)
def _violation(
    x: np.ndarray, lb: np.ndarray, ub: np.ndarray, G: np.ndarray, h: np.ndarray
) -> float:
    """Largest violation of ``lb ≤ x ≤ ub`` and ``G x ≤ h`` (0 if none)."""
    v = 0.0
    for i in range(lb.shape[0]):
        v = max(v, lb[i] - x[i], x[i] - ub[i])
    for i in range(G.shape[0]):
        r = -h[i]
        for j in range(x.shape[0]):
            r += G[i, j] * x[j]
        v = max(v, r)
    return v


@njit(cache=True)
def _bounds(
    n_box: int, lb: np.ndarray, ub: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``bupper``, ``blower`` of daqp: the n_box simple bounds first (±inf → ±1e30), then h."""
    m = h.shape[0]
    lo = np.full(n_box, -_INF)
    up = np.full(n_box, _INF)
    for i in range(min(n_box, lb.shape[0])):
        lo[i] = max(lb[i], -_INF)
    for i in range(min(n_box, ub.shape[0])):
        up[i] = min(ub[i], _INF)
    bupper = np.empty(n_box + m)
    blower = np.full(n_box + m, -_INF)
    bupper[:n_box] = up
    blower[:n_box] = lo
    bupper[n_box:] = h
    return lo, up, bupper, blower


@lru_cache(maxsize=64)
def _unbounded(m: int) -> np.ndarray:
    """−1e30 (m,): a template, copied for each call (daqp takes writable buffers)."""
    return np.full(m, -_INF)


def solve_daqp(problem: qpsolvers.Problem, tolerance: float = 1e-6) -> QPResult:
    """Solve a dense ``problem`` without equality constraints by ``daqp.solve``.

    Parameters
    ----------
    problem
        ``min ½xᵀPx + qᵀx`` s.t. ``Gx ≤ h``, ``lb ≤ x ≤ ub`` (dense arrays,
        P positive definite; ``A``, ``b`` must be None).
    tolerance
        Largest constraint violation accepted in a returned point.

    Returns
    -------
    QPResult
        As :func:`uvms_opt.qp.solve` (backend ``"daqp"``).
    """
    t0 = time.perf_counter()
    if problem.A is not None:
        return QPResult(None, "failed: solve_daqp takes no equality constraints", "daqp", 0.0)
    n = problem.q.shape[0]
    G = problem.G if problem.G is not None else np.zeros((0, n))
    h = problem.h if problem.h is not None else _EMPTY
    if problem.lb is None and problem.ub is None:
        lb = ub = _EMPTY
        bupper, blower = h, _unbounded(h.shape[0]).copy()
    else:
        lb = problem.lb if problem.lb is not None else _EMPTY
        ub = problem.ub if problem.ub is not None else _EMPTY
        lb, ub, bupper, blower = _bounds(n, lb, ub, h)
    sense = np.zeros(bupper.shape[0], dtype=np.intc)
    try:
        x, _, flag, _ = daqp.solve(
            problem.P, problem.q, G, bupper, blower, sense, primal_tol=_PRIMAL_TOL
        )
    except Exception as exc:  # reported, never raised (as uvms_opt.qp.solve)
        return QPResult(None, f"failed: {type(exc).__name__}: {exc}", "daqp", _since(t0))
    elapsed = _since(t0)
    if flag <= 0:
        status = _EXITFLAGS.get(flag, f"failed: daqp exitflag {flag}")
        return QPResult(None, status, "daqp", elapsed)
    viol = _violation(x, lb, ub, G, h)
    if not viol <= tolerance:
        return QPResult(x, "infeasible", "daqp", elapsed, viol)
    return QPResult(x, "optimal", "daqp", elapsed, viol)


def _since(t0: float) -> float:
    return time.perf_counter() - t0
