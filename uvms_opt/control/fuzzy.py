r"""Fuzzy compensator (30)–(31): ``u_fuzzy = ρ δ̂ + ε`` with ρ scheduled per actuated axis.

The compensator of the paper (§4.4) adds ``u_fuzzy`` to the IDC estimate δ̂;
each gain ρ_i comes from the Table-1 Mamdani system (:mod:`.mamdani`) on two
normalized error magnitudes, paired as in Table 2 (:data:`TABLE2_PAIRS`),
denormalized by ρ_max,i (``docs/model.md`` §9, "Fuzzy compensator").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numba import njit

from ..exceptions import DimensionError, ParameterError
from .mamdani import (
    LABELS,
    RULE_TABLE,
    _centroid_of_cuts,
    _check_discretization,
    _clip01,
    _discrete_centroid,
    _firing,
    _sampled_labels,
    _triangles,
    mamdani_centroid,
    mamdani_centroids,
)

__all__ = [
    "LABELS",
    "RULE_TABLE",
    "TABLE2_PAIRS",
    "FuzzyCompensator",
    "mamdani_centroid",
    "mamdani_centroids",
]

#: Table 2, 0-based into the 9-vector e of the paper's UVMS (three joints): (i, j) means
#: ρ_i = f(|e_i|, |e_j|). ρ1(e1,e6), ρ2(e2,e6), ρ3(e3,e5), ρ5(e5,e3), ρ6(e6,e2), ρ7(e7,e2),
#: ρ8(e8,e9), ρ9(e9,e8); index 3 (roll) has no pair and ρ4 = 0.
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

_TABLE2_DOF = 9  # the coordinates Table 2 pairs: 6 + the paper's 3 joints
_ROLL = 3
_PAIRS = np.array(TABLE2_PAIRS, dtype=np.int64)  # (8, 2)


# --------------------------------------------------------------------------- kernel


@njit(cache=True)
def _gains_exact(e: np.ndarray, params: np.ndarray, pairs: np.ndarray, rho: np.ndarray) -> bool:
    """ρ (6+n,) of the exact system for error e (6+n,); params rows: ρ_max, 1/scale.

    ``pairs`` (p, 2) are the (i, j) of ρ_i = f(|e_i|, |e_j|); False on NaN.
    """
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


def _vector(name: str, value: object, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    return a


def _check_pairs(pairs: Sequence[tuple[int, int]] | None, n_dof: int) -> np.ndarray:
    """The pairs (p, 2) as an int64 array: Table 2's by default (9 coordinates only)."""
    if pairs is None:
        if n_dof != _TABLE2_DOF:
            raise ParameterError(
                "pairs",
                f"Table 2 pairs the {_TABLE2_DOF} coordinates of a 3-joint UVMS; give the "
                f"(i, j) pairs of ρ_i = f(|e_i|, |e_j|) for these {n_dof} coordinates",
            )
        return _PAIRS
    try:
        a = np.array(pairs)
    except (TypeError, ValueError):
        a = np.zeros((0, 0))
    ok = (
        a.ndim == 2
        and a.shape[1:] == (2,)
        and a.shape[0] > 0
        and np.issubdtype(a.dtype, np.integer)
        and bool(((a >= 0) & (a < n_dof)).all())
    )
    if not ok:
        raise ParameterError("pairs", f"expected (i, j) index pairs in [0, {n_dof}), got {pairs!r}")
    i = a[:, 0]
    if np.unique(i).size != i.size or (i == _ROLL).any() or (i == a[:, 1]).any():
        raise ParameterError(
            "pairs",
            "each ρ_i at most once, never ρ_4 (roll, index 3, not actuated) and with "
            f"j ≠ i, got {pairs!r}",
        )
    out = np.ascontiguousarray(a, dtype=np.int64)
    out.setflags(write=False)
    return out


class FuzzyCompensator:
    r"""Fuzzy compensator (30): ``u_fuzzy = ρ δ̂ + ε`` with ρ from Tables 1–2.

    For each pair (i, j) of ``pairs``,
    :math:`ρ_i = ρ_{\max,i}\, c(\mathrm{clip}(|e_i|/s_i), \mathrm{clip}(|e_j|/s_j))`
    with c the Mamdani centroid (:func:`mamdani_centroid`), so
    :math:`ρ_i ∈ [ρ_{\max,i}/9,\ 8ρ_{\max,i}/9]`; ρ_i = 0 on the coordinates no
    pair schedules. ρ_4 (roll, not actuated) is always 0 and ``rho_max[3]`` is
    not used. The control law (31) is then ``u_c = u − u_fuzzy``. The size 6+n
    is that of ``rho_max`` (n joints).

    Parameters
    ----------
    rho_max
        Denormalization gains ρ_max ≥ 0 [-], shape (6+n,).
    scales
        Normalization scales s > 0 of |e| (units of e: m for 0..2, rad for
        the others), shape (6+n,); |e_i| ≥ s_i saturates the input at 1.
    epsilon
        The constant vector ε of (30) (units of δ̂: N for 0..2, N·m for the
        others), shape (6+n,); finite, with ε_4 = ``epsilon[3]`` = 0.
    discretization
        None (default) for the exact centroid; N for scikit-fuzzy's
        discretized centroid on N points (slow; for comparison only).
    pairs
        The (i, j) of ρ_i = f(|e_i|, |e_j|), 0-based; None: Table 2
        (:data:`TABLE2_PAIRS`, for the paper's 6 + 3 coordinates only).

    Raises
    ------
    DimensionError
        ``scales`` or ``epsilon`` not of the shape of ``rho_max``.
    ParameterError
        Values out of range; the field is named (``rho_max``, ``scales``,
        ``epsilon``, ``discretization``, ``pairs``).
    """

    __slots__ = (
        "_discretization",
        "_epsilon",
        "_n",
        "_pairs",
        "_params",
        "_rho_max",
        "_scales",
    )

    def __init__(
        self,
        rho_max: npt.ArrayLike,
        scales: npt.ArrayLike,
        epsilon: npt.ArrayLike,
        discretization: int | None = None,
        pairs: Sequence[tuple[int, int]] | None = None,
    ) -> None:
        rho = np.array(rho_max, dtype=np.float64)
        if rho.ndim != 1 or rho.shape[0] <= _ROLL + 2:
            raise ParameterError(
                "rho_max", f"expected a vector of 6 + n_joints gains, got shape {rho.shape}"
            )
        n = rho.shape[0]
        s = _vector("scales", scales, n).copy()
        eps = _vector("epsilon", epsilon, n).copy()
        if not (np.isfinite(rho).all() and (rho >= 0.0).all()):
            raise ParameterError("rho_max", f"must be finite and ≥ 0, got {rho.tolist()}")
        if not (np.isfinite(s).all() and (s > 0.0).all()):
            raise ParameterError("scales", f"must be finite and > 0, got {s.tolist()}")
        if not np.isfinite(eps).all():
            raise ParameterError("epsilon", f"must be finite, got {eps.tolist()}")
        if eps[_ROLL] != 0.0:
            raise ParameterError(
                f"epsilon[{_ROLL}]", f"must be 0 (roll, not actuated), got {eps[_ROLL]}"
            )
        self._discretization = _check_discretization(discretization)
        self._pairs = _check_pairs(pairs, n)
        self._n = n
        for a in (rho, s, eps):
            a.setflags(write=False)
        self._rho_max = rho
        self._scales = s
        self._epsilon = eps
        params = np.empty((2, n))  # rows: ρ_max, 1/scale
        params[0] = rho
        params[1] = 1.0 / s
        params.setflags(write=False)
        self._params = params

    @property
    def n_dof(self) -> int:
        """Size 6+n of e, δ̂ and ρ."""
        return self._n

    @property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        """The (i, j) of ρ_i = f(|e_i|, |e_j|), 0-based."""
        return tuple((int(i), int(j)) for i, j in self._pairs)

    @property
    def rho_max(self) -> np.ndarray:
        """Denormalization gains ρ_max [-], (6+n,), read-only."""
        return self._rho_max

    @property
    def scales(self) -> np.ndarray:
        """Normalization scales s of |e|, (6+n,), read-only."""
        return self._scales

    @property
    def epsilon(self) -> np.ndarray:
        """Constant vector ε of (30), (6+n,), read-only."""
        return self._epsilon

    @property
    def discretization(self) -> int | None:
        """None for the exact centroid, else the number of universe points."""
        return self._discretization

    def normalized_inputs(self, e: np.ndarray) -> np.ndarray:
        """Clipped normalized magnitudes clip(|e| / s, 0, 1) [-], (6+n,)."""
        a = _vector("e", e, self._n)
        return np.clip(np.abs(a) / self._scales, 0.0, 1.0)

    def gains(self, e: np.ndarray) -> np.ndarray:
        """Fuzzy gains ρ (6+n,) [-] for the joint-space error e (6+n,) of (17).

        Parameters
        ----------
        e
            Joint-space tracking error [m, rad], shape (6+n,); ±inf saturate,
            NaN is rejected.

        Returns
        -------
        numpy.ndarray
            ρ, shape (6+n,), with ρ_4 = ``rho[3]`` = 0.

        Raises
        ------
        DimensionError
            ``e`` is not of shape (6+n,).
        ParameterError
            ``e`` contains NaN.
        """
        a = _vector("e", e, self._n)
        rho = np.empty(self._n)
        if self._discretization is None:
            ok = _gains_exact(a, self._params, self._pairs, rho)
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
        for i, j in self._pairs:
            rho[i] = self._rho_max[i] * _discrete_centroid(x[i], x[j], u, mf)
        return True

    def compensation(self, e: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """Fuzzy compensation u_fuzzy = ρ ⊙ δ̂ + ε of (30), shape (6+n,).

        Parameters
        ----------
        e
            Joint-space tracking error [m, rad], shape (6+n,).
        delta_hat
            IDC estimate δ̂ of the lumped uncertainty [N, N·m], shape (6+n,).

        Returns
        -------
        numpy.ndarray
            u_fuzzy [N, N·m], shape (6+n,); subtract it from u as in (31).

        Raises
        ------
        DimensionError
            ``e`` or ``delta_hat`` is not of shape (6+n,).
        ParameterError
            ``e`` contains NaN.
        """
        d = _vector("delta_hat", delta_hat, self._n)
        return self.gains(e) * d + self._epsilon

    def __repr__(self) -> str:
        pairs = "" if self._pairs is _PAIRS else f", pairs={self.pairs}"
        return (
            f"FuzzyCompensator(rho_max={self._rho_max.tolist()}, scales={self._scales.tolist()}, "
            f"epsilon={self._epsilon.tolist()}, discretization={self._discretization}{pairs})"
        )
