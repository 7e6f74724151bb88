"""DAQP through its own API: the same :class:`qpsolvers.Problem`, less overhead.

A strict hierarchy solves two or three small dense QPs per planning period,
so the hierarchical planner's default path calls ``daqp.solve`` directly on
the problem it built (the overhead of going through qpsolvers is measured in
``docs/benchmarks.md``). :func:`solve_daqp` returns the same
:class:`~.solve.QPResult` as :func:`~.solve.solve` (``tests/test_hqp.py``
checks both agree). The problem sizes change between levels, so no
``daqp.Model`` is kept. The thruster allocation's box QP keeps its size and
Hessian: :class:`DaqpBoxModel` holds one ``daqp.Model`` and updates its data in
place (the native path of :class:`~uvms_opt.allocation.QPAllocator`).
:data:`DAQP_EXIT_FLAGS` and :func:`daqp_status` name daqp's exit flags for both.
Both refuse NaN (and infinite or huge entries where no bound is meant) with an
``"invalid input: …"`` status and call ``"optimal"`` only a finite point
within tolerance; the checks are compiled loops, cheap beside the solve.
"""

from __future__ import annotations

import math
import time
from ctypes import c_int

import daqp
import numpy as np
import qpsolvers
from numba import njit

from ..exceptions import ParameterError
from .checks import (
    LOWER,
    MAX_ENTRY,
    UPPER,
    as_float64,
    check_finite,
    dense_ok,
    dense_violation,
    entry_status,
    within_range,
)
from .solve import QPResult, check_problem

__all__ = ["BOX_TOLERANCE", "DAQP_EXIT_FLAGS", "DaqpBoxModel", "daqp_status", "solve_daqp"]

_INF = 1e30  # daqp's "no bound"
_EMPTY = np.zeros(0)
_NO_ROWS = np.zeros((0, 0))
BOX_TOLERANCE = 1e-6
"""The largest box violation :meth:`DaqpBoxModel.solve` accepts in an ``"optimal"`` x
(daqp's own primal tolerance)."""
_PRIMAL_TOL = 1e-9  # daqp's default 1e-6 leaves the bounds' rows violated by up to 1e-6

DAQP_EXIT_FLAGS: dict[int, str] = {
    -1: "infeasible",
    -2: "failed: daqp: cycling detected",
    -3: "failed: daqp: unbounded",
    -4: "failed: daqp: iteration limit",
    -5: "failed: daqp: non-convex problem",
    -6: "failed: daqp: overdetermined initial active set",
}
"""The :class:`~.solve.QPResult` status of each of daqp's failing exit flags (≤ 0;
1 and 2, optimal and soft-optimal, are successes); daqp documentation, "parameters"."""


def daqp_status(flag: int) -> str:
    """The status of daqp exit flag ``flag`` ≤ 0 (:data:`DAQP_EXIT_FLAGS`; unknown flags named)."""
    return DAQP_EXIT_FLAGS.get(flag, f"failed: daqp exit flag {flag}")


@njit(cache=True)
def _violation(
    x: np.ndarray, lb: np.ndarray, ub: np.ndarray, G: np.ndarray, h: np.ndarray
) -> float:
    """Largest violation of ``lb ≤ x ≤ ub``, ``G x ≤ h`` (0: none; inf: x or a residual NaN)."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return math.inf
    v = 0.0
    for i in range(lb.shape[0]):
        r = max(lb[i] - x[i], x[i] - ub[i])
        if r > v:
            v = r
        elif r != r:
            return math.inf
    for i in range(G.shape[0]):
        r = -h[i]
        for j in range(x.shape[0]):
            r += G[i, j] * x[j]
        if r > v:
            v = r
        elif r != r:
            return math.inf
    return v


@njit(cache=True)
def _prepare(
    P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray,
    n_box: int,
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """(solvable, lo, up, bupper, blower): the data checked, then daqp's bounds.

    The check is :func:`~.checks.dense_ok`; the bounds are the n_box simple
    bounds first (±inf → ±1e30; none: n_box = 0), then h.
    """
    m = h.shape[0]
    if not dense_ok(P, q, G, h, lb, ub):
        return False, lb, ub, h, h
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
    return True, lo, up, bupper, blower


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

    Raises
    ------
    ParameterError
        ``problem.A`` given.
    ArgumentTypeError, DimensionError
        A malformed problem (:func:`~.solve.check_problem`), detected when daqp
        (or the finiteness check) fails on it: the problems of the hot path
        are not checked beforehand.

    Notes
    -----
    As :func:`~uvms_opt.qp.solve`: NaN, or an infinite or huge entry
    (:data:`~.checks.MAX_ENTRY`) where no bound is meant, gives ``"invalid
    input: <argument>: …"`` without a solve (:func:`~.checks.check_finite`);
    ``"optimal"`` only for a finite x within ``tolerance``. The check is one
    compiled pass over the data.
    """
    t0 = time.perf_counter()
    if problem.A is not None:
        raise ParameterError("problem.A", "solve_daqp takes no equality constraints")
    n = problem.q.shape[0]
    G = problem.G if problem.G is not None else np.zeros((0, n))
    h = problem.h if problem.h is not None else _EMPTY
    lb = problem.lb if problem.lb is not None else _EMPTY
    ub = problem.ub if problem.ub is not None else _EMPTY
    n_box = 0 if problem.lb is None and problem.ub is None else n
    try:
        solvable, lb, ub, bupper, blower = _prepare(problem.P, problem.q, G, h, lb, ub, n_box)
    except Exception as exc:  # not arrays numba takes: name a malformed argument, else report
        check_problem(problem, tolerance=tolerance)
        invalid = check_finite(problem)
        cast, _ = as_float64(problem)
        if invalid is None and cast is not problem:  # int data: solved as float64
            return solve_daqp(cast, tolerance)
        status = invalid or f"failed: daqp: {type(exc).__name__}: {exc}"
        return QPResult(None, status.splitlines()[0], "daqp", _since(t0))
    if not solvable:
        check_problem(problem, tolerance=tolerance)
        status = check_finite(problem) or "failed: daqp: the data checks disagree"
        return QPResult(None, status, "daqp", _since(t0))
    sense = np.zeros(bupper.shape[0], dtype=np.intc)
    try:
        x, _, flag, _ = daqp.solve(
            problem.P, problem.q, G, bupper, blower, sense, primal_tol=_PRIMAL_TOL
        )
    except Exception as exc:  # the solver's failure is reported (as uvms_opt.qp.solve)
        check_problem(problem, tolerance=tolerance)  # ... unless the problem is malformed
        invalid = check_finite(problem)  # complex data pass the compiled check
        if invalid is not None:
            return QPResult(None, invalid, "daqp", _since(t0))
        cast, _ = as_float64(problem)
        if cast is not problem:  # int (or float32) data: daqp takes float64 only
            return solve_daqp(cast, tolerance)
        return QPResult(None, f"failed: {type(exc).__name__}: {exc}", "daqp", _since(t0))
    elapsed = _since(t0)
    if flag <= 0:
        check_problem(problem, tolerance=tolerance)
        return QPResult(None, daqp_status(flag), "daqp", elapsed)
    viol = _violation(x, lb, ub, G, h)
    if not viol <= tolerance:
        if not np.all(np.isfinite(x)):
            return QPResult(None, "failed: daqp returned a non-finite x", "daqp", elapsed)
        return QPResult(x, "infeasible", "daqp", elapsed, viol)
    return QPResult(x, "optimal", "daqp", elapsed, viol)


def _since(t0: float) -> float:
    return time.perf_counter() - t0


class DaqpBoxModel:
    """A reused ``daqp.Model`` of ``min ½xᵀPx + fᵀx`` s.t. ``lb ≤ x ≤ ub``, P constant.

    Set up once; each :meth:`solve` updates the data in place (the box only
    when it changes), which keeps daqp's working set from the previous solve.

    Parameters
    ----------
    P
        The Hessian (n, n), symmetric positive definite.
    lower, upper
        The default box (n,), used by :meth:`solve` without a box.

    Attributes
    ----------
    f
        The linear term (n,): write it in place, then call :meth:`solve` (daqp
        keeps a reference to this buffer and re-reads it on every update).
        After an ``f`` out of range (``"invalid input: f: …"``) it is zeroed
        and the model set up again on the default box.
    model
        The ``daqp.Model`` (its ``settings`` may be changed).

    Raises
    ------
    ParameterError
        ``P``, ``lower`` or ``upper`` not finite (naming it), ``P`` of shape
        (0, 0) (no variable), or daqp cannot set the problem up (``P`` not
        positive definite).
    """

    def __init__(self, P: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        n = P.shape[0]
        if n == 0:
            raise ParameterError("P", "a box model needs at least one variable, got shape (0, 0)")
        for name, value in (("P", P), ("lower", lower), ("upper", upper)):
            if entry_status(name, np.asarray(value, dtype=float)) is not None:
                raise ParameterError(
                    name, f"must be finite, |entry| <= {MAX_ENTRY:.0e}, got {np.asarray(value)}"
                )
        self._lower = np.array(lower, dtype=float)
        self._upper = np.array(upper, dtype=float)
        # daqp keeps references to these buffers and re-reads them on update():
        # they are owned here and only ever written in place.
        self.f = np.zeros(n)
        self._bu = self._upper.copy()
        self._bl = self._lower.copy()
        self._box_is_default = True
        self._P = np.array(P, dtype=float)
        self.model = daqp.Model()
        self._setup()

    def _setup(self) -> None:
        """Set the problem up on a new ``daqp.Model`` (no working set)."""
        n = self._P.shape[0]
        self.model = daqp.Model()
        flag, _ = self.model.setup(
            self._P, self.f, np.zeros((0, n)), self._bu, self._bl, np.zeros(n, dtype=c_int)
        )
        if flag < 0:
            raise ParameterError("P", f"daqp could not set up the problem (flag {flag})")

    def solve(
        self, lb: np.ndarray | None = None, ub: np.ndarray | None = None, check: bool = True
    ) -> tuple[np.ndarray | None, str]:
        """(x (n,), ``"optimal"``) or (None, the status) for the current ``f``.

        Parameters
        ----------
        lb, ub
            The box (n,) of this solve; None: the default box.
        check
            Check ``f``, the box and x (below). False: the caller has checked
            ``f`` and the box and checks x (the allocator's hot path, which
            builds ``f`` from a checked u_c); daqp's exit flag only.

        Returns
        -------
        x, status
            With ``check``: ``"optimal"`` only for a finite x within
            :data:`BOX_TOLERANCE` of the box; else x is None and the status
            is :func:`daqp_status` of the exit flag, ``"invalid input: f: …"``
            (an entry of ``f`` NaN or beyond ±:data:`~.checks.MAX_ENTRY`),
            ``"invalid input: lb: …"`` / ``ub`` (NaN, or beyond MAX_ENTRY on
            the wrong side), ``"infeasible"`` (x outside the box) or
            ``"failed: daqp returned a non-finite x"``.
        """
        if lb is None or ub is None:
            if self._box_is_default:
                self.model.update(f=self.f)  # the box in the buffers is unchanged
                x, _, flag, _ = self.model.solve()
                return self._outcome(x, flag, check)
            lb, ub = self._lower, self._upper
            self._box_is_default = True
        else:
            box = _box_status(lb, ub) if check else None
            if box is not None:
                return None, box
            self._box_is_default = False
        self._bu[:] = ub
        self._bl[:] = lb
        self.model.update(f=self.f, bupper=self._bu, blower=self._bl)
        x, _, flag, _ = self.model.solve()
        return self._outcome(x, flag, check)

    def _outcome(self, x: np.ndarray, flag: int, check: bool) -> tuple[np.ndarray | None, str]:
        if not check:
            return (x, "optimal") if flag > 0 else (None, daqp_status(flag))
        status = entry_status("f", self.f)
        if status is not None:  # daqp may call it infeasible, or solve it
            self.f[:] = 0.0  # set up again, on the default box: no working set to trust
            self._bu[:], self._bl[:] = self._upper, self._lower
            self._box_is_default = True
            self._setup()
            return None, status
        if flag <= 0:
            return None, daqp_status(flag)
        if not within_range(x):
            return None, "failed: daqp returned a non-finite x"
        if not dense_violation(x, _NO_ROWS, _EMPTY, _NO_ROWS, _EMPTY, self._bl, self._bu) <= (
            BOX_TOLERANCE
        ):
            return None, "infeasible"
        return x, "optimal"


def _box_status(lb: np.ndarray, ub: np.ndarray) -> str | None:
    """``"invalid input: lb: …"`` (NaN or above MAX_ENTRY) or ``ub`` (NaN or below), else None."""
    lower = entry_status("lb", np.asarray(lb, dtype=float), LOWER)
    return lower if lower is not None else entry_status("ub", np.asarray(ub, dtype=float), UPPER)
