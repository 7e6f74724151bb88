"""The sparse QP of one SQP iteration: its matrices, row selection and KKT residuals."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

__all__ = ["QPSubproblem"]


@dataclass(frozen=True, eq=False)
class QPSubproblem:
    """The sparse QP of one SQP iteration, in the step d = Δx.

    ``min ½ dᵀ P d + qᵀ d  s.t.  lower ≤ L d ≤ upper,  A d = b`` over the rows
    :attr:`rows` selects; :attr:`G`, :attr:`h` are the same rows in
    qpsolvers' one-sided form ``G d ≤ h`` (``G = [L; −L]``, ``h = [upper;
    −lower]``, scipy CSC).

    Attributes
    ----------
    P, q
        The objective: Gauss–Newton Hessian + ρI (n_x, n_x), ∇f(x) (n_x,).
    L, lower, upper
        Every scaled inequality row linearized at x (n_rows, n_x), its bounds on L d.
    A, b
        The linear equalities on d.
    labels
        (n_rows,) descriptions of L's rows (``"effort T3 at t = 1.50 s"``).
    rows
        Which rows the QP carries (n_rows,) bool (all by default; the SQP
        leaves out rows far from their bounds and checks them after the solve).
    proximal
        ρ in P.
    """

    P: sp.csc_matrix
    q: np.ndarray
    L: sp.csr_matrix
    lower: np.ndarray
    upper: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    labels: tuple[str, ...]
    rows: np.ndarray
    proximal: float = 0.0

    @property
    def n_variables(self) -> int:
        """Size of d."""
        return int(self.q.shape[0])

    @property
    def gradient(self) -> np.ndarray:
        """∇f(x) (n_x,)."""
        return self.q

    @property
    def row_index(self) -> np.ndarray:
        """Indices of the carried rows."""
        return np.flatnonzero(self.rows)

    @property
    def G(self) -> sp.csc_matrix:
        """``[L; −L]`` on the carried rows."""
        Ls = self.L[self.row_index]
        return sp.vstack([Ls, -Ls], format="csc")

    @property
    def h(self) -> np.ndarray:
        """``[upper; −lower]`` on the carried rows."""
        i = self.row_index
        return np.concatenate([self.upper[i], -self.lower[i]])

    def with_rows(self, rows: np.ndarray) -> QPSubproblem:
        """The same QP carrying ``rows`` (bool, n_rows)."""
        return replace(self, rows=np.asarray(rows, dtype=bool))

    def with_proximal(self, rho: float) -> QPSubproblem:
        """The same QP with ρ = ``rho`` in P."""
        P = (self.P + (rho - self.proximal) * sp.eye(self.n_variables)).tocsc()
        return replace(self, P=P, proximal=float(rho))

    def with_bounds(self, lower: np.ndarray, upper: np.ndarray) -> QPSubproblem:
        """The same QP with other bounds on L d (a second-order correction)."""
        return replace(self, lower=lower, upper=upper)

    def row_multipliers(self, z: np.ndarray) -> np.ndarray:
        """λ (n_rows,) on L's rows from the one-sided z of G (zero on rows not carried)."""
        lam = np.zeros(self.lower.size)
        i = self.row_index
        lam[i] = z[: i.size] - z[i.size :]
        return lam

    def excess(self, d: np.ndarray) -> np.ndarray:
        """How far L d lies outside [lower, upper] per row (n_rows,) (0 inside)."""
        v = self.L @ d
        return np.maximum(v - self.upper, 0.0) + np.maximum(self.lower - v, 0.0)

    def kkt_residuals(self, d: np.ndarray, z: np.ndarray, y: np.ndarray) -> dict[str, float]:
        """The KKT residuals of (d, z ≥ 0 on G's rows, y on A's): ∞-norms, complementarity."""
        G, h = self.G, self.h
        stationarity = self.P @ d + self.q + G.T @ z + self.A.T @ y
        slack = h - G @ d
        return {
            "stationarity": float(np.abs(stationarity).max()),
            "primal_inequality": float(max(0.0, -slack.min())) if slack.size else 0.0,
            "primal_equality": float(np.abs(self.A @ d - self.b).max()) if self.b.size else 0.0,
            "dual": float(max(0.0, -z.min())) if z.size else 0.0,
            "complementarity": float(np.abs(z * slack).max()) if z.size else 0.0,
        }
