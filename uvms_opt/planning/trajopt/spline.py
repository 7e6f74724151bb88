r"""The uniform cubic B-spline that carries ξ_d(t) between the knots (docs/trajopt.md).

On [0, T] cut into K intervals of length h, ξ(t) = Σ_j B_j(t) c_j with K + 3
control points c_j (6+n,) and the uniform cubic basis: on interval k,
u = (t − t_k)/h ∈ [0, 1],

    ξ(t) = b0(u) c_k + b1(u) c_{k+1} + b2(u) c_{k+2} + b3(u) c_{k+3},
    b0 = (1 − u)³/6, b1 = (3u³ − 6u² + 4)/6, b2 = (−3u³ + 3u² + 3u + 1)/6, b3 = u³/6.

It is C² (ξ, ξ̇, ξ̈ continuous, ξ⃛ constant per interval), and every value and
derivative at a time is a linear map of four consecutive control points: the
problem's matrices are banded. The decision vector is ``x = c.ravel()``
(control point-major, (K + 3)(6+n),).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...exceptions import ParameterError

__all__ = ["CubicBSpline"]


def _basis(u: np.ndarray, order: int) -> np.ndarray:
    """The four basis weights (…, 4) of ``order`` 0..3 at u ∈ [0, 1] (per unit interval)."""
    u = np.asarray(u, dtype=float)
    if order == 0:
        cols = [(1 - u) ** 3 / 6, (3 * u**3 - 6 * u**2 + 4) / 6,
                (-3 * u**3 + 3 * u**2 + 3 * u + 1) / 6, u**3 / 6]  # fmt: skip
    elif order == 1:
        cols = [-((1 - u) ** 2) / 2, (3 * u**2 - 4 * u) / 2, (-3 * u**2 + 2 * u + 1) / 2, u**2 / 2]
    elif order == 2:
        cols = [1 - u, 3 * u - 2, 1 - 3 * u, u]
    elif order == 3:
        one = np.ones_like(u)
        cols = [-one, 3 * one, -3 * one, one]
    else:
        raise ParameterError("order", f"must be 0, 1, 2 or 3, got {order}")
    return np.stack(cols, axis=-1)


@dataclass(frozen=True)
class CubicBSpline:
    """A uniform cubic B-spline over [0, duration] with ``n_intervals`` intervals.

    Attributes
    ----------
    duration
        T [s].
    n_intervals
        K ≥ 1.
    size
        Dimension of each control point (6+n).
    """

    duration: float
    n_intervals: int
    size: int

    def __post_init__(self) -> None:
        if not self.duration > 0.0:
            raise ParameterError("duration", f"must be > 0 [s], got {self.duration}")
        if self.n_intervals < 1:
            raise ParameterError("n_intervals", f"must be ≥ 1, got {self.n_intervals}")

    @classmethod
    def with_spacing(cls, duration: float, spacing: float, size: int) -> CubicBSpline:
        """The spline of ``round(duration / spacing)`` (at least 1) equal intervals."""
        return cls(float(duration), max(1, round(duration / spacing)), int(size))

    @property
    def h(self) -> float:
        """The knot spacing [s]."""
        return self.duration / self.n_intervals

    @property
    def n_points(self) -> int:
        """K + 3 control points."""
        return self.n_intervals + 3

    @property
    def n_variables(self) -> int:
        """(K + 3)(6+n) decision variables."""
        return self.n_points * self.size

    @property
    def knots(self) -> np.ndarray:
        """t_k = k h (K + 1,) [s]."""
        return np.arange(self.n_intervals + 1) * self.h

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval index k (…,) and local u ∈ [0, 1] (…,) of the times t (clipped to [0, T])."""
        s = np.clip(np.asarray(t, dtype=float), 0.0, self.duration) / self.h
        k = np.minimum(np.floor(s).astype(np.int64), self.n_intervals - 1)
        return k, s - k

    def weights(self, t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        """(k (n_t,), w (n_t, 4)): ``d^order ξ/dt^order (t) = Σ_j w_j c_{k+j}``."""
        k, u = self.locate(np.atleast_1d(t))
        return k, _basis(u, order) / self.h**order

    def scalar_matrix(self, t: np.ndarray, order: int) -> sp.csr_matrix:
        """(n_t, K + 3) sparse: the ``order``-th derivative at t of a scalar spline."""
        k, w = self.weights(t, order)
        rows = np.repeat(np.arange(k.size), 4)
        cols = (k[:, None] + np.arange(4)).ravel()
        return sp.csr_matrix((w.ravel(), (rows, cols)), shape=(k.size, self.n_points))

    def matrix(self, t: np.ndarray, order: int) -> sp.csr_matrix:
        """(n_t (6+n), (K + 3)(6+n)) sparse: ``d^order ξ/dt^order`` at t, stacked per time."""
        return sp.kron(self.scalar_matrix(t, order), sp.eye(self.size), format="csr")

    def evaluate(self, control: np.ndarray, t: np.ndarray, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative at t (n_t, 6+n) of the control points (K + 3, 6+n)."""
        k, w = self.weights(t, order)
        idx = k[:, None] + np.arange(4)
        return np.einsum("tj,tjd->td", w, control[idx])

    def jerk_matrix(self) -> sp.csr_matrix:
        """(K (6+n), (K + 3)(6+n)): ξ⃛ on each interval (constant there) [per s³]."""
        mid = (np.arange(self.n_intervals) + 0.5) * self.h
        return self.matrix(mid, 3)
