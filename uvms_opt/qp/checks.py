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
from numbers import Real
from typing import Any

import numpy as np
import qpsolvers
from numba import njit

from ..exceptions import ArgumentTypeError, ParameterError

__all__ = ["INVALID_INPUT", "LOWER", "MAGNITUDE", "MAX_ENTRY", "UPPER", "InvalidInputError",
           "InvalidInputTypeError", "as_float64", "check_convex", "check_dtypes",
           "check_finite", "check_time", "dense_ok", "dense_violation", "dtype_status",
           "entry_status", "first_out_of_range", "time_status",
           "within_range"]  # fmt: skip

INVALID_INPUT = "invalid input"
"""The status prefix of a solve refused for its data: ``"invalid input: <argument>:
<value> at [<index>] (<accepted>)"``, e.g. ``"invalid input: problem.q: nan at [1]
(|entry| <= 1e+150)"``."""



class InvalidInputError(ParameterError):
    """An argument out of range where no result carries the status, raised as one line.

    ``str(error)`` is the status form, ``"invalid input: <field>: <value>
    (<accepted>)"``; ``field`` names the argument (a ``ValueError`` too).
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(field, message)
        self.args = (f"{INVALID_INPUT}: {field}: {message}",)


class InvalidInputTypeError(InvalidInputError, ArgumentTypeError):
    """As :class:`InvalidInputError`, for an argument of a type not accepted (a TypeError too)."""


def time_status(t: object, finite: bool = True) -> str | None:
    """None if ``t`` is a time [s], else its ``"invalid input: t: …"`` status.

    A time is a real number, not a bool, not NaN and (``finite``) not ±inf; the
    status is the same text :func:`check_time` raises.
    """
    if type(t) is float and (t - t == 0.0 or (not finite and t == t)):  # the loop's case
        return None
    accepted = "a finite time [s]" if finite else "a time [s], not NaN"
    if isinstance(t, bool | np.bool_):
        return f"{INVALID_INPUT}: t: {t} ({accepted}, not a bool)"
    if not isinstance(t, Real):
        return f"{INVALID_INPUT}: t: {t!r:.40} ({accepted}, a real number, got {type(t).__name__})"
    value = float(t)
    if math.isnan(value) or (finite and math.isinf(value)):
        return f"{INVALID_INPUT}: t: {value} ({accepted})"
    return None


def check_time(t: object, finite: bool = True) -> float:
    """``t`` [s] as a float, or raise its ``invalid input: t: …`` line (:func:`time_status`).

    Raises
    ------
    InvalidInputTypeError
        ``t`` is not a real number, or a bool (an :class:`~uvms_opt.exceptions.ArgumentTypeError`).
    InvalidInputError
        ``t`` is NaN, or (``finite``) ±inf (a :class:`~uvms_opt.exceptions.ParameterError`).
    """
    status = time_status(t, finite)
    if status is None:
        return float(t)  # type: ignore[arg-type]
    message = status.removeprefix(f"{INVALID_INPUT}: t: ")
    if isinstance(t, bool | np.bool_) or not isinstance(t, Real):
        raise InvalidInputTypeError("t", message)
    raise InvalidInputError("t", message)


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
_REAL = "fiu"  # the dtype kinds of real numbers: float, int, unsigned int
_FIELDS = ("P", "q", "G", "h", "A", "b", "lb", "ub")

SYMMETRY_RTOL = 1e-9
"""P is symmetric when every ``|P - Pᵀ|`` entry is at most this times max|P|."""
PSD_RTOL = 1e-9
"""P is positive semidefinite when its smallest eigenvalue is ≥ −PSD_RTOL·max|eig|."""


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


def dtype_status(name: str, value: Any) -> str | None:
    """None if ``value`` holds real numbers (a float, int or unsigned dtype), else its status.

    bool, complex, object and string data are refused: ``"invalid input: <name>:
    expected real numbers, got dtype <dtype>"``. One attribute look-up for an
    array (a scipy sparse matrix too); other values go through ``np.asarray``.
    """
    dtype = getattr(value, "dtype", None)
    if not isinstance(dtype, np.dtype):
        try:
            dtype = np.asarray(value).dtype
        except (TypeError, ValueError):
            return f"{INVALID_INPUT}: {name}: expected real numbers, got {type(value).__name__}"
    if dtype.kind in _REAL:
        return None
    return f"{INVALID_INPUT}: {name}: expected real numbers, got dtype {dtype}"


def check_dtypes(problem: qpsolvers.Problem, initvals: np.ndarray | None = None) -> str | None:
    """None if every array of the problem (and ``initvals``) holds real numbers.

    Else the :func:`dtype_status` of the first that does not.
    """
    for name in _FIELDS:
        value = getattr(problem, name)
        if value is not None and getattr(value, "dtype", None) not in _FLOAT64:
            found = dtype_status(f"problem.{name}", value)
            if found is not None:
                return found
    return None if initvals is None else dtype_status("initvals", initvals)


_FLOAT64 = (np.dtype(np.float64),)


def as_float64(
    problem: qpsolvers.Problem, initvals: np.ndarray | None = None
) -> tuple[qpsolvers.Problem, np.ndarray | None]:
    """The problem and warm start with every array as float64 (the same objects if they are).

    Every backend then sees the same numbers (daqp takes float64 only; others
    cast int data themselves). Call after :func:`check_dtypes`.
    """
    fields = {name: getattr(problem, name) for name in _FIELDS}
    if all(v is None or getattr(v, "dtype", None) in _FLOAT64 for v in fields.values()):
        cast = problem
    else:
        cast = qpsolvers.Problem(**{  # type: ignore[arg-type]
            k: None if v is None else (v.astype(np.float64) if hasattr(v, "tocsc")
                                       else np.asarray(v, dtype=np.float64))
            for k, v in fields.items()
        })  # fmt: skip
    if initvals is not None and getattr(initvals, "dtype", None) not in _FLOAT64:
        initvals = np.asarray(initvals, dtype=np.float64)
    return cast, initvals


def check_convex(P: Any) -> str | None:
    """None if P (n, n) is symmetric positive semidefinite, else ``"invalid input: problem.P: …"``.

    Symmetric: ``max|P − Pᵀ| ≤`` :data:`SYMMETRY_RTOL` ``· max|P|``; positive
    semidefinite: smallest eigenvalue ``≥ −``:data:`PSD_RTOL` ``· max|eig|``
    (``np.linalg.eigvalsh``). P finite and float64 (:func:`check_finite`,
    :func:`as_float64`); a sparse P is densified.
    """
    a = P.toarray() if hasattr(P, "tocsc") else np.asarray(P)
    if a.size == 0:
        return None
    scale = float(np.max(np.abs(a)))
    skew = np.abs(a - a.T)
    worst = float(np.max(skew))
    if not worst <= SYMMETRY_RTOL * scale:
        i, j = (int(k) for k in np.unravel_index(int(np.argmax(skew)), skew.shape))
        return (
            f"{INVALID_INPUT}: problem.P: not symmetric: |P - Pᵀ| = {worst:.3g} at [{i}, {j}]"
            f" (<= {SYMMETRY_RTOL:.0e} max|P| = {SYMMETRY_RTOL * scale:.3g})"
        )
    eig = np.linalg.eigvalsh(a)
    bound = -PSD_RTOL * float(np.max(np.abs(eig)))
    if not eig[0] >= bound:
        return (
            f"{INVALID_INPUT}: problem.P: not positive semidefinite: smallest eigenvalue"
            f" {eig[0]:.3g} (>= -{PSD_RTOL:.0e} max|eig| = {bound:.3g})"
        )
    return None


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

    An array of bool, complex, object or string data is refused first
    (:func:`check_dtypes`): ``"invalid input: problem.q: expected real numbers,
    got dtype complex128"``.

    Raises
    ------
    ArgumentTypeError
        An array argument whose entries cannot be read as numbers.
    """
    wrong = check_dtypes(problem, initvals)
    if wrong is not None:
        return wrong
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
