r"""The two-input Mamdani system of Table 1, exact or as scikit-fuzzy discretizes it.

:func:`mamdani_centroid` and :func:`mamdani_centroids` (and the compiled
kernels that :class:`~uvms_opt.control.fuzzy.FuzzyCompensator` calls) give the
defuzzified output c ∈ [1/9, 8/9] of one pair of normalized inputs. The system
(``docs/model.md`` §9, "Fuzzy compensator"):

* four labels ZE, PS, PM, PB (:data:`LABELS`), triangles on [0, 1] peaked at
  0, 1/3, 2/3, 1 (shoulders at the ends: ZE = (0, 0, 1/3), PB = (2/3, 1, 1));
  the output uses the same four labels;
* min implication (AND = min), max aggregation, centroid defuzzification;
* the rule base of Table 1 (:data:`RULE_TABLE`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from numba import njit

from ..exceptions import DimensionError, ParameterError

__all__ = ["LABELS", "RULE_TABLE", "mamdani_centroid", "mamdani_centroids"]

#: Linguistic labels of the inputs and of the output, index 0..3.
LABELS: tuple[str, ...] = ("ZE", "PS", "PM", "PB")

#: Table 1: consequent label index of rule (row = label of x_i, column = label of x_j)::
#:
#:     ZE: ZE ZE PS PM
#:     PS: PS PS PM PB
#:     PM: PM PM PB PB
#:     PB: PB PB PB PB
RULE_TABLE: tuple[tuple[int, ...], ...] = (
    (0, 0, 1, 2),
    (1, 1, 2, 3),
    (2, 2, 3, 3),
    (3, 3, 3, 3),
)

_RULES = np.array(RULE_TABLE, dtype=np.int64)  # (4, 4)
#: (a, b, c) of the four triangles, as passed to scikit-fuzzy's ``trimf``.
_ABC = (
    (0.0, 0.0, 1.0 / 3.0),
    (0.0, 1.0 / 3.0, 2.0 / 3.0),
    (1.0 / 3.0, 2.0 / 3.0, 1.0),
    (2.0 / 3.0, 1.0, 1.0),
)
_MAX_DISCRETIZATION = 1_000_000


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _clip01(x: float) -> float:
    """Clip to [0, 1]; NaN stays NaN (caught by the callers)."""
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(cache=True)
def _firing(mu_i: np.ndarray, mu_j: np.ndarray, w: np.ndarray) -> None:
    """Output cut levels w_k = max over rules → k of min(μ_a(x_i), μ_b(x_j)), in place (4,)."""
    for k in range(4):
        w[k] = 0.0
    for a in range(4):
        for b in range(4):
            v = min(mu_i[a], mu_j[b])
            k = _RULES[a, b]
            if v > w[k]:
                w[k] = v


@njit(cache=True)
def _triangles(x: float, mu: np.ndarray) -> None:
    """Exact memberships of x ∈ [0, 1] in ZE, PS, PM, PB, in place (4,)."""
    for k in range(4):
        mu[k] = max(0.0, 1.0 - abs(3.0 * x - k))


@njit(cache=True)
def _mu_local(t: float, a: float, b: float) -> float:
    """Aggregated membership between two peaks: max(min(a, 1 − t), min(b, t))."""
    return max(min(a, 1.0 - t), min(b, t))


@njit(cache=True)
def _interval_moments(a: float, b: float) -> tuple[float, float]:
    """Exact ∫₀¹ μ dt and ∫₀¹ t μ dt of μ(t) = max(min(a, 1 − t), min(b, t))."""
    la = min(a, 1.0 - a)
    lb = min(b, 1.0 - b)
    l1 = min(la, lb)
    l2 = max(la, lb)
    # Knots 0 ≤ l1 ≤ l2 ≤ 1/2 ≤ 1 − l2 ≤ 1 − l1 ≤ 1 hold every kink; μ is linear between.
    area = 0.0
    moment = 0.0
    t0 = 0.0
    f0 = _mu_local(t0, a, b)
    for n in range(6):
        if n == 0:
            t1 = l1
        elif n == 1:
            t1 = l2
        elif n == 2:
            t1 = 0.5
        elif n == 3:
            t1 = 1.0 - l2
        elif n == 4:
            t1 = 1.0 - l1
        else:
            t1 = 1.0
        f1 = _mu_local(t1, a, b)
        dt = t1 - t0
        area += 0.5 * dt * (f0 + f1)
        moment += dt * (t0 * (2.0 * f0 + f1) + t1 * (f0 + 2.0 * f1)) / 6.0
        t0 = t1
        f0 = f1
    return area, moment


@njit(cache=True)
def _centroid_of_cuts(w: np.ndarray) -> float:
    """Exact centroid on [0, 1] of max_k min(w_k, T_k(y)); 0 if every w_k is 0."""
    area = 0.0
    moment = 0.0
    for k in range(3):
        a_k, m_k = _interval_moments(w[k], w[k + 1])
        area += a_k
        moment += k * a_k + m_k
    if area <= 0.0:
        return 0.0
    return moment / (3.0 * area)


@njit(cache=True)
def _exact_centroid(x_i: float, x_j: float) -> float:
    """Exact Mamdani centroid of one clipped input pair."""
    mu_i = np.empty(4)
    mu_j = np.empty(4)
    w = np.empty(4)
    _triangles(_clip01(x_i), mu_i)
    _triangles(_clip01(x_j), mu_j)
    _firing(mu_i, mu_j, w)
    return _centroid_of_cuts(w)


@njit(cache=True)
def _exact_centroids(x_i: np.ndarray, x_j: np.ndarray, out: np.ndarray) -> None:
    """Vectorized :func:`_exact_centroid` over flat arrays, in place."""
    mu_i = np.empty(4)
    mu_j = np.empty(4)
    w = np.empty(4)
    for n in range(x_i.shape[0]):
        _triangles(_clip01(x_i[n]), mu_i)
        _triangles(_clip01(x_j[n]), mu_j)
        _firing(mu_i, mu_j, w)
        out[n] = _centroid_of_cuts(w)


@njit(cache=True)
def _crossings(u: np.ndarray, mf: np.ndarray, level: float, out: np.ndarray, m: int) -> int:
    """Append to ``out[m:]`` where the sampled ``mf`` crosses ``level``; new count.

    Mirrors scikit-fuzzy's ``_interp_universe_fast`` (strict ``>`` at level 0).
    """
    for i in range(u.shape[0] - 1):
        if level == 0.0:
            s0 = mf[i] > level
            s1 = mf[i + 1] > level
        else:
            s0 = mf[i] >= level
            s1 = mf[i + 1] >= level
        if s0 != s1:
            out[m] = u[i] + (level - mf[i]) * (u[i + 1] - u[i]) / (mf[i + 1] - mf[i])
            m += 1
    return m


@njit(cache=True)
def _discrete_centroid(x_i: float, x_j: float, u: np.ndarray, mf: np.ndarray) -> float:
    """scikit-fuzzy 0.5 ControlSystemSimulation centroid on universe u (N,), labels mf (4, N)."""
    mu_i = np.empty(4)
    mu_j = np.empty(4)
    w = np.empty(4)
    xi = _clip01(x_i)
    xj = _clip01(x_j)
    for k in range(4):
        mu_i[k] = np.interp(xi, u, mf[k])
        mu_j[k] = np.interp(xj, u, mf[k])
    _firing(mu_i, mu_j, w)
    n = u.shape[0]
    extra = np.empty(4 * n)
    m = 0
    for k in range(4):
        m = _crossings(u, mf[k], w[k], extra, m)
    y = np.unique(np.concatenate((u, extra[:m])))
    f = np.zeros(y.shape[0])
    for k in range(4):
        f = np.maximum(f, np.minimum(w[k], np.interp(y, u, mf[k])))
    # scikit-fuzzy's defuzz.centroid, branch for branch.
    sum_moment_area = 0.0
    sum_area = 0.0
    for i in range(1, y.shape[0]):
        x1 = y[i - 1]
        x2 = y[i]
        y1 = f[i - 1]
        y2 = f[i]
        if (y1 == 0.0 and y2 == 0.0) or x1 == x2:
            continue
        if y1 == y2:
            moment = 0.5 * (x1 + x2)
            area = (x2 - x1) * y1
        elif y1 == 0.0:
            moment = 2.0 / 3.0 * (x2 - x1) + x1
            area = 0.5 * (x2 - x1) * y2
        elif y2 == 0.0:
            moment = 1.0 / 3.0 * (x2 - x1) + x1
            area = 0.5 * (x2 - x1) * y1
        else:
            moment = 2.0 / 3.0 * (x2 - x1) * (y2 + 0.5 * y1) / (y1 + y2) + x1
            area = 0.5 * (x2 - x1) * (y1 + y2)
        sum_moment_area += moment * area
        sum_area += area
    if sum_area <= 0.0:
        return 0.0
    return sum_moment_area / sum_area


@njit(cache=True)
def _discrete_centroids(
    x_i: np.ndarray, x_j: np.ndarray, u: np.ndarray, mf: np.ndarray, out: np.ndarray
) -> None:
    """Vectorized :func:`_discrete_centroid` over flat arrays, in place."""
    for n in range(x_i.shape[0]):
        out[n] = _discrete_centroid(x_i[n], x_j[n], u, mf)


# --------------------------------------------------------------------------- helpers


def _trimf(x: np.ndarray, abc: tuple[float, float, float]) -> np.ndarray:
    """scikit-fuzzy's ``trimf`` (same branches, same arithmetic), shape of x."""
    a, b, c = abc
    y = np.zeros(len(x))
    if a != b:
        idx = np.nonzero(np.logical_and(a < x, x < b))[0]
        y[idx] = (x[idx] - a) / float(b - a)
    if b != c:
        idx = np.nonzero(np.logical_and(b < x, x < c))[0]
        y[idx] = (c - x[idx]) / float(c - b)
    y[x == b] = 1.0
    return y


@lru_cache(maxsize=16)
def _sampled_labels(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Universe ``linspace(0, 1, n)`` (n,) and the four sampled labels (4, n), read-only."""
    u = np.linspace(0.0, 1.0, n)
    mf = np.array([_trimf(u, abc) for abc in _ABC])
    u.setflags(write=False)
    mf.setflags(write=False)
    return u, mf


def _check_discretization(discretization: int | None) -> int | None:
    if discretization is None:
        return None
    if (
        isinstance(discretization, bool)
        or not isinstance(discretization, int | np.integer)
        or not 2 <= discretization <= _MAX_DISCRETIZATION
    ):
        raise ParameterError(
            "discretization",
            f"expected None (exact) or an integer in [2, {_MAX_DISCRETIZATION}], "
            f"got {discretization!r}",
        )
    return int(discretization)


def _check_input(name: str, x: float) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a number in [0, 1] (clipped), got {x!r}") from None
    if math.isnan(v):
        raise ParameterError(name, "must not be NaN (values are clipped to [0, 1])")
    return v


# --------------------------------------------------------------------------- public API


def mamdani_centroid(x_i: float, x_j: float, discretization: int | None = None) -> float:
    r"""Defuzzified output of the Table-1 Mamdani system for one input pair.

    Parameters
    ----------
    x_i, x_j
        Normalized error magnitudes |e_i|/s_i, |e_j|/s_j [-]; clipped to [0, 1]
        (±inf allowed, NaN rejected).
    discretization
        None for the exact continuous centroid; an integer N ∈ [2, 10⁶] for
        scikit-fuzzy's centroid on the universe ``linspace(0, 1, N)``.

    Returns
    -------
    float
        Centroid c ∈ [1/9, 8/9] of the aggregated output membership [-].

    Raises
    ------
    ParameterError
        ``x_i`` / ``x_j`` NaN or not a number, ``discretization`` out of range.

    Notes
    -----
    **Exact** (default). The aggregated output membership
    :math:`μ(y) = \max_k \min(w_k, T_k(y))` (firing strengths :math:`w_k`, output
    triangles :math:`T_k`) is piecewise linear. On each interval between adjacent
    peaks, :math:`y = (k + t)/3`, :math:`t ∈ [0, 1]`, only labels k (falling edge
    1 − t) and k + 1 (rising edge t) are non-zero, so
    :math:`μ = \max(\min(a, 1 − t), \min(b, t))` with :math:`a = w_k`,
    :math:`b = w_{k+1}`. Every kink of that function lies in
    {0, min(a, 1−a), min(b, 1−b), 1/2, max(a, 1−a), max(b, 1−b), 1}: the clip
    corners (t = 1 − a, t = b), the plateau/edge crossings (t = a, t = 1 − b) and
    the edge/edge crossing (t = 1/2). These seven knots come out sorted without a
    sort, μ is linear between them, and :math:`∫μ` and :math:`∫yμ` are summed
    exactly segment by segment (trapezoid and its first moment): the continuous
    centroid up to floating-point rounding.

    **Discretized** (``discretization=N``). A re-implementation of scikit-fuzzy
    0.5's ``ControlSystemSimulation`` on the universe ``linspace(0, 1, N)`` for
    inputs and output: memberships sampled with ``trimf``, inputs fuzzified by
    linear interpolation of the samples, output universe upsampled with the
    points where each sampled label crosses its cut level, then scikit-fuzzy's
    piecewise-linear centroid. It exists to compare with scikit-fuzzy exactly;
    its distance from the exact mode is O(1/N²) away from the input vertices 1/3
    and 2/3 and O(1/N) in the grid cells that contain them (N ≡ 1 mod 3 puts
    the vertices on the grid: O(1/N²) everywhere).

    Max–min inference is not monotone where adjacent rules share a consequent
    (e.g. row ZE, columns ZE and PS, both ZE): their max dips to 1/2 halfway, so
    c rises and falls back (the size of the dip: ``docs/model.md`` §9).
    """
    xi = _check_input("x_i", x_i)
    xj = _check_input("x_j", x_j)
    n = _check_discretization(discretization)
    if n is None:
        return float(_exact_centroid(xi, xj))
    u, mf = _sampled_labels(n)
    return float(_discrete_centroid(xi, xj, u, mf))


def mamdani_centroids(
    x_i: npt.ArrayLike, x_j: npt.ArrayLike, discretization: int | None = None
) -> np.ndarray:
    """Vectorized :func:`mamdani_centroid` over broadcast arrays.

    Parameters
    ----------
    x_i, x_j
        Normalized error magnitudes [-], any broadcast-compatible shapes;
        clipped to [0, 1], NaN rejected.
    discretization
        As in :func:`mamdani_centroid`.

    Returns
    -------
    numpy.ndarray
        Centroids [-], the broadcast shape of ``x_i`` and ``x_j``.

    Raises
    ------
    ParameterError
        NaN inputs, ``discretization`` out of range.
    DimensionError
        Shapes that do not broadcast.
    """
    a = np.asarray(x_i, dtype=np.float64)
    b = np.asarray(x_j, dtype=np.float64)
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise DimensionError("x_j", a.shape, b.shape) from None
    for name, v in (("x_i", a), ("x_j", b)):
        if np.isnan(v).any():
            raise ParameterError(name, "must not contain NaN (values are clipped to [0, 1])")
    n = _check_discretization(discretization)
    fa = np.ascontiguousarray(a).ravel()
    fb = np.ascontiguousarray(b).ravel()
    out = np.empty(fa.shape[0])
    if n is None:
        _exact_centroids(fa, fb, out)
    else:
        u, mf = _sampled_labels(n)
        _discrete_centroids(fa, fb, u, mf, out)
    return out.reshape(a.shape)
