"""What a QP's data may hold, and the ``"invalid input"`` status of data that does not.

A backend handed NaN, an infinite matrix entry or one whose square overflows
answers anything: ``optimal`` with a NaN x, the optimum of another problem,
``infeasible`` for a feasible one, or 20–120 s of iterations (proxqp on
P = 1e300; docs/reliability.md). :func:`check_finite` refuses such data before
any backend sees it and names the first offending argument and entry; a
compiled pass answers for the usual (dense, valid) problem, the named
diagnosis runs only when that pass fails.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import qpsolvers
from numba import njit

from ..exceptions import ArgumentTypeError

__all__ = ["INVALID_INPUT", "LOWER", "MAGNITUDE", "MAX_ENTRY", "UPPER", "check_finite",
           "dense_ok", "dense_violation", "entry_status", "first_out_of_range",
           "within_range"]  # fmt: skip

INVALID_INPUT = "invalid input"
"""The status prefix of a solve refused for its data: ``"invalid input: <argument>:
<value> at [<index>] (<accepted>)"``, e.g. ``"invalid input: problem.q: nan at [1]
(|entry| <= 1e+150)"``."""

MAX_ENTRY = 1e150
"""The largest magnitude accepted in a problem's data: its square is finite (beyond,
a quadratic form overflows). Bounds beyond it on their open side (h, ub above,
lb below) mean no bound, as ±inf do."""

MAGNITUDE = f"|entry| <= {MAX_ENTRY:.0e}"
"""The range of P, q, G, A, b and a warm start."""
UPPER = f"entry >= -{MAX_ENTRY:.0e} (+inf: no bound)"
"""The range of an upper bound (h, ub)."""
LOWER = f"entry <= {MAX_ENTRY:.0e} (-inf: no bound)"
"""The range of a lower bound (lb)."""

_ACCEPTED = {
    "P": MAGNITUDE, "q": MAGNITUDE, "G": MAGNITUDE, "h": UPPER,
    "A": MAGNITUDE, "b": MAGNITUDE, "lb": LOWER, "ub": UPPER,
}  # fmt: skip
_NONE_1 = np.zeros(0)
_NONE_2 = np.zeros((0, 0))


@njit(cache=True)
def _within(a: np.ndarray) -> bool:
    """Every entry of the 2-D ``a`` within ±MAX_ENTRY (False for NaN)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not abs(a[i, j]) <= MAX_ENTRY:
                return False
    return True


@njit(cache=True)
def dense_ok(
    P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> bool:
    """True if P, q, G are within ±MAX_ENTRY, h and ub ≥ −MAX_ENTRY, lb ≤ MAX_ENTRY (no NaN).

    One compiled pass (P (n, n), G (m, n) dense; empty arrays for absent fields).
    """
    if not (_within(P) and _within(G)):
        return False
    for i in range(q.shape[0]):
        if not abs(q[i]) <= MAX_ENTRY:
            return False
    for i in range(h.shape[0]):
        if not h[i] >= -MAX_ENTRY:
            return False
    for i in range(ub.shape[0]):
        if not ub[i] >= -MAX_ENTRY:
            return False
    for i in range(lb.shape[0]):
        if not lb[i] <= MAX_ENTRY:
            return False
    return True


@njit(cache=True)
def first_out_of_range(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> int:
    """0 if the 1-D arrays a, b, c lie within ±MAX_ENTRY, else 1, 2 or 3: the first that does not.

    One compiled pass (NaN is out of range): a caller's cheap gate before
    naming the entry with :func:`entry_status`.
    """
    if not within_range(a):
        return 1
    if not within_range(b):
        return 2
    if not within_range(c):
        return 3
    return 0


@njit(cache=True)
def within_range(v: np.ndarray) -> bool:
    """True if every entry of the 1-D ``v`` lies within ±MAX_ENTRY (False for NaN, ±inf)."""
    for i in range(v.shape[0]):
        if not abs(v[i]) <= MAX_ENTRY:
            return False
    return True


@njit(cache=True)
def dense_violation(
    x: np.ndarray, G: np.ndarray, h: np.ndarray, A: np.ndarray, b: np.ndarray,
    lb: np.ndarray, ub: np.ndarray,
) -> float:  # fmt: skip
    """Largest violation of ``G x ≤ h``, ``A x = b``, ``lb ≤ x ≤ ub`` at x (0: none).

    Dense G (m, n), A (p, n); empty arrays for absent fields. inf when x or
    a residual is NaN (a NaN residual is no bound: Python's ``max`` and
    ``np.nanmax`` would drop it).
    """
    n = x.shape[0]
    for j in range(n):
        if not math.isfinite(x[j]):
            return math.inf
    v = 0.0
    for i in range(G.shape[0] + A.shape[0]):
        eq = i >= G.shape[0]
        k = i - G.shape[0] if eq else i
        r = -b[k] if eq else -h[k]
        for j in range(n):
            r += (A[k, j] if eq else G[k, j]) * x[j]
        if eq:
            r = abs(r)
        if r > v:
            v = r
        elif r != r:
            return math.inf
    for j in range(lb.shape[0]):
        r = lb[j] - x[j]
        if r > v:
            v = r
        elif r != r:
            return math.inf
    for j in range(ub.shape[0]):
        r = x[j] - ub[j]
        if r > v:
            v = r
        elif r != r:
            return math.inf
    return v


def entry_status(name: str, values: np.ndarray, accepted: str = MAGNITUDE) -> str | None:
    """The ``"invalid input: …"`` status of the first entry of ``values`` out of range, or None.

    The status reads ``"invalid input: <name>: <value> at [<index>] (<accepted>)"``;
    ``accepted`` is :data:`MAGNITUDE`, :data:`UPPER` or :data:`LOWER`. NaN is
    out of every range.
    """
    if accepted == UPPER:
        ok = values >= -MAX_ENTRY
    elif accepted == LOWER:
        ok = values <= MAX_ENTRY
    else:
        ok = np.abs(values) <= MAX_ENTRY
    if ok.all():
        return None
    index = tuple(int(i) for i in np.argwhere(~ok)[0])
    where = ", ".join(map(str, index))
    return f"{INVALID_INPUT}: {name}: {values[index]} at [{where}] ({accepted})"


def _values(value: Any, name: str) -> np.ndarray:
    """The stored numbers of an array argument (a sparse matrix's nonzeros) as floats."""
    data = value.data if hasattr(value, "tocsc") else value
    try:
        return np.asarray(data, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, f"expected real numbers: {exc}") from exc


def _fast(problem: qpsolvers.Problem, initvals: np.ndarray | None) -> bool:
    """The compiled pass over a dense problem; False when it cannot answer (or says no)."""
    P, G, A = problem.P, problem.G, problem.A
    if not isinstance(P, np.ndarray) or not isinstance(G, np.ndarray | None):
        return False
    try:
        ok = dense_ok(
            P, problem.q, _NONE_2 if G is None else G,
            _NONE_1 if problem.h is None else problem.h,
            _NONE_1 if problem.lb is None else problem.lb,
            _NONE_1 if problem.ub is None else problem.ub,
        )  # fmt: skip
        if ok and A is not None:
            b = _NONE_1 if problem.b is None else problem.b
            ok = isinstance(A, np.ndarray) and dense_ok(_NONE_2, b, A, _NONE_1, _NONE_1, _NONE_1)
        if ok and initvals is not None:
            ok = dense_ok(_NONE_2, initvals, _NONE_2, _NONE_1, _NONE_1, _NONE_1)
    except Exception:  # not arrays the compiled pass takes (dtype, dimensions)
        return False
    return bool(ok)


def check_finite(problem: qpsolvers.Problem, initvals: np.ndarray | None = None) -> str | None:
    """None if the problem's numbers can be solved, else its ``"invalid input: …"`` status.

    P, q, G, A, b and ``initvals`` must lie within ±:data:`MAX_ENTRY`; h and
    ub at or above −MAX_ENTRY (+inf: no bound), lb at or below MAX_ENTRY
    (−inf: no bound). NaN is accepted nowhere. The status names the first
    offending argument and entry (:func:`entry_status`), e.g.
    ``"invalid input: problem.h: nan at [0] (entry >= -1e+150 (+inf: no bound))"``.

    Parameters
    ----------
    problem
        A problem of consistent shapes (:func:`~.solve.check_problem`).
    initvals
        None or the warm start (n,).

    Raises
    ------
    ArgumentTypeError
        An array argument that does not hold real numbers.
    """
    if _fast(problem, initvals):
        return None
    for name, accepted in _ACCEPTED.items():
        value = getattr(problem, name)
        if value is None:
            continue
        found = entry_status(f"problem.{name}", _values(value, f"problem.{name}"), accepted)
        if found is not None:
            return found
    if initvals is not None:
        return entry_status("initvals", _values(initvals, "initvals"))
    return None
