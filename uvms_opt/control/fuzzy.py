r"""Fuzzy compensator (30)–(31): a two-input Mamdani system per actuated axis.

The compensator of the paper (§4.4) adds ``u_fuzzy = ρ δ̂ + ε`` to the IDC
estimate δ̂, with the gain ρ_i scheduled by a Mamdani fuzzy system on two
normalized joint-space error magnitudes (Tables 1 and 2; SPEC §7):

* inputs :math:`x_i = \mathrm{clip}(|e_i| / s_i, 0, 1)`,
  :math:`x_j = \mathrm{clip}(|e_j| / s_j, 0, 1)` with per-axis scales
  :math:`s`;
* four labels ZE, PS, PM, PB, triangles on [0, 1] peaked at 0, 1/3, 2/3, 1
  (shoulders at the ends: ZE = (0, 0, 1/3), PB = (2/3, 1, 1)); the output uses
  the same four labels;
* min implication (AND = min), max aggregation, centroid defuzzification;
* rule base (Table 1), rows :math:`x_i` ZE..PB, columns :math:`x_j` ZE..PB::

      ZE: ZE ZE PS PM
      PS: PS PS PM PB
      PM: PM PM PB PB
      PB: PB PB PB PB

* denormalization :math:`ρ_i = ρ_{\max,i}\, c(x_i, x_j)`, with the centroid
  :math:`c ∈ [1/9, 8/9]` (the centroids of ZE and PB alone).

Two defuzzifiers are provided.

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
exactly segment by segment (trapezoid and its first moment). The result is the
continuous centroid up to floating-point rounding (≈ 1e-16).

**Discretized** (``discretization=N``). A faithful re-implementation of
scikit-fuzzy 0.5's ``ControlSystemSimulation`` on the universe
``linspace(0, 1, N)`` for inputs and output: memberships sampled with
``trimf``, inputs fuzzified by linear interpolation of the samples, output
universe upsampled with the points where each sampled label crosses its cut
level, then scikit-fuzzy's piecewise-linear centroid. It exists to compare
with scikit-fuzzy exactly; the distance from the exact mode is O(1/N²) away
from the input vertices 1/3 and 2/3 and O(1/N) in the grid cells that contain
them (N ≡ 1 mod 3 puts the vertices on the grid: O(1/N²) everywhere).

Max–min inference is not monotone where adjacent rules share a consequent
(e.g. row ZE, columns ZE and PS, both ZE): their max dips to 1/2 halfway, so
the output rises and falls back. c is non-decreasing in x_i (x_j) on every
label cell whose four rules strictly increase along x_i (x_j); elsewhere it
dips by at most ≈ 0.030 (measured on a 1201² grid), i.e. 3 % of ρ_max.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from numba import njit

from ..exceptions import DimensionError, ParameterError

__all__ = [
    "LABELS",
    "RULE_TABLE",
    "TABLE2_PAIRS",
    "FuzzyCompensator",
    "mamdani_centroid",
    "mamdani_centroids",
]

#: Linguistic labels of the inputs and of the output, index 0..3.
LABELS: tuple[str, ...] = ("ZE", "PS", "PM", "PB")

#: Table 1: consequent label index of rule (row = label of x_i, column = label of x_j).
RULE_TABLE: tuple[tuple[int, ...], ...] = (
    (0, 0, 1, 2),
    (1, 1, 2, 3),
    (2, 2, 3, 3),
    (3, 3, 3, 3),
)

#: Table 2, 0-based into the 9-vector e: (i, j) means ρ_i = f(|e_i|, |e_j|).
#: ρ1(e1,e6), ρ2(e2,e6), ρ3(e3,e5), ρ5(e5,e3), ρ6(e6,e2), ρ7(e7,e2), ρ8(e8,e9), ρ9(e9,e8);
#: index 3 (roll) has no pair and ρ4 = 0.
TABLE2_PAIRS: tuple[tuple[int, int], ...] = (
    (0, 5),
    (1, 5),
    (2, 4),
    (4, 2),
    (5, 1),
    (6, 1),
    (7, 8),
    (8, 7),
)

_N_DOF = 9
_ROLL = 3
_RULES = np.array(RULE_TABLE, dtype=np.int64)  # (4, 4)
_PAIRS = np.array(TABLE2_PAIRS, dtype=np.int64)  # (8, 2)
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


@njit(cache=True)
def _gains_exact(e: np.ndarray, params: np.ndarray, pairs: np.ndarray, rho: np.ndarray) -> bool:
    """ρ (9,) of the exact system for error e (9,); params rows: ρ_max, 1/scale. False on NaN."""
    mu_i = np.empty(4)
    mu_j = np.empty(4)
    w = np.empty(4)
    for k in range(rho.shape[0]):
        if math.isnan(e[k]):
            return False
        rho[k] = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        _triangles(_clip01(abs(e[i]) * params[1, i]), mu_i)
        _triangles(_clip01(abs(e[j]) * params[1, j]), mu_j)
        _firing(mu_i, mu_j, w)
        rho[i] = params[0, i] * _centroid_of_cuts(w)
    return True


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


def _vector(name: str, value: object) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (_N_DOF,):
        raise DimensionError(name, (_N_DOF,), a.shape)
    return a


# --------------------------------------------------------------------------- public API


def mamdani_centroid(x_i: float, x_j: float, discretization: int | None = None) -> float:
    """Defuzzified output of the Table-1 Mamdani system for one input pair.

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


class FuzzyCompensator:
    r"""Fuzzy compensator (30): ``u_fuzzy = ρ δ̂ + ε`` with ρ from Tables 1–2.

    For each pair (i, j) of :data:`TABLE2_PAIRS`,
    :math:`ρ_i = ρ_{\max,i}\, c(\mathrm{clip}(|e_i|/s_i), \mathrm{clip}(|e_j|/s_j))`
    with c the Mamdani centroid (:func:`mamdani_centroid`), so
    :math:`ρ_i ∈ [ρ_{\max,i}/9,\ 8ρ_{\max,i}/9]`. ρ_4 (roll, not actuated) is
    always 0 and ``rho_max[3]`` is not used. The control law (31) is then
    ``u_c = u − u_fuzzy``.

    Parameters
    ----------
    rho_max
        Denormalization gains ρ_max ≥ 0 [-], shape (9,).
    scales
        Normalization scales s > 0 of |e| (units of e: m for 0..2, rad for
        3..8), shape (9,); |e_i| ≥ s_i saturates the input at 1.
    epsilon
        The constant vector ε of (30) (units of δ̂: N for 0..2, N·m for
        3..5 and the joints), shape (9,); finite, with ε_4 = ``epsilon[3]`` = 0.
    discretization
        None (default) for the exact centroid; N for scikit-fuzzy's
        discretized centroid on N points (slow; for comparison only).

    Raises
    ------
    DimensionError
        An argument is not of shape (9,).
    ParameterError
        Values out of range; the field is named (``rho_max``, ``scales``,
        ``epsilon``, ``discretization``).
    """

    __slots__ = ("_discretization", "_epsilon", "_params", "_rho_max", "_scales")

    def __init__(
        self,
        rho_max: npt.ArrayLike,
        scales: npt.ArrayLike,
        epsilon: npt.ArrayLike,
        discretization: int | None = None,
    ) -> None:
        rho = _vector("rho_max", rho_max).copy()
        s = _vector("scales", scales).copy()
        eps = _vector("epsilon", epsilon).copy()
        if not (np.isfinite(rho).all() and (rho >= 0.0).all()):
            raise ParameterError("rho_max", f"must be finite and ≥ 0, got {rho.tolist()}")
        if not (np.isfinite(s).all() and (s > 0.0).all()):
            raise ParameterError("scales", f"must be finite and > 0, got {s.tolist()}")
        if not np.isfinite(eps).all():
            raise ParameterError("epsilon", f"must be finite, got {eps.tolist()}")
        if eps[_ROLL] != 0.0:
            raise ParameterError(
                "epsilon", f"epsilon[3] (roll, not actuated) must be 0, got {eps[_ROLL]}"
            )
        self._discretization = _check_discretization(discretization)
        for a in (rho, s, eps):
            a.setflags(write=False)
        self._rho_max = rho
        self._scales = s
        self._epsilon = eps
        params = np.empty((2, _N_DOF))  # rows: ρ_max, 1/scale
        params[0] = rho
        params[1] = 1.0 / s
        params.setflags(write=False)
        self._params = params

    @property
    def rho_max(self) -> np.ndarray:
        """Denormalization gains ρ_max [-], (9,), read-only."""
        return self._rho_max

    @property
    def scales(self) -> np.ndarray:
        """Normalization scales s of |e|, (9,), read-only."""
        return self._scales

    @property
    def epsilon(self) -> np.ndarray:
        """Constant vector ε of (30), (9,), read-only."""
        return self._epsilon

    @property
    def discretization(self) -> int | None:
        """None for the exact centroid, else the number of universe points."""
        return self._discretization

    def normalized_inputs(self, e: np.ndarray) -> np.ndarray:
        """Clipped normalized magnitudes clip(|e| / s, 0, 1) [-], (9,)."""
        a = _vector("e", e)
        return np.clip(np.abs(a) / self._scales, 0.0, 1.0)

    def gains(self, e: np.ndarray) -> np.ndarray:
        """Fuzzy gains ρ (9,) [-] for the joint-space error e (9,) of (17).

        Parameters
        ----------
        e
            Joint-space tracking error [m, rad], shape (9,); ±inf saturate,
            NaN is rejected.

        Returns
        -------
        numpy.ndarray
            ρ, shape (9,), with ρ_4 = ``rho[3]`` = 0.

        Raises
        ------
        DimensionError
            ``e`` is not of shape (9,).
        ParameterError
            ``e`` contains NaN.
        """
        a = _vector("e", e)
        rho = np.empty(_N_DOF)
        if self._discretization is None:
            ok = _gains_exact(a, self._params, _PAIRS, rho)
        else:
            ok = self._gains_discrete(a, rho, self._discretization)
        if not ok:
            raise ParameterError("e", "must not contain NaN")
        return rho

    def _gains_discrete(self, e: np.ndarray, rho: np.ndarray, n: int) -> bool:
        if np.isnan(e).any():
            return False
        u, mf = _sampled_labels(n)
        x = np.clip(np.abs(e) / self._scales, 0.0, 1.0)
        rho[:] = 0.0
        for i, j in TABLE2_PAIRS:
            rho[i] = self._rho_max[i] * _discrete_centroid(x[i], x[j], u, mf)
        return True

    def compensation(self, e: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """Fuzzy compensation u_fuzzy = ρ ⊙ δ̂ + ε of (30), shape (9,).

        Parameters
        ----------
        e
            Joint-space tracking error [m, rad], shape (9,).
        delta_hat
            IDC estimate δ̂ of the lumped uncertainty [N, N·m], shape (9,).

        Returns
        -------
        numpy.ndarray
            u_fuzzy [N, N·m], shape (9,); subtract it from u as in (31).

        Raises
        ------
        DimensionError
            ``e`` or ``delta_hat`` is not of shape (9,).
        ParameterError
            ``e`` contains NaN.
        """
        d = _vector("delta_hat", delta_hat)
        return self.gains(e) * d + self._epsilon

    def __repr__(self) -> str:
        return (
            f"FuzzyCompensator(rho_max={self._rho_max.tolist()}, scales={self._scales.tolist()}, "
            f"epsilon={self._epsilon.tolist()}, discretization={self._discretization})"
        )
