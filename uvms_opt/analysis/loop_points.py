"""The linearized sampled loop's results: operating points, one point, points along a run.

Built by :class:`uvms_opt.analysis.SampledLoop` (:mod:`.loop` has the map and
its layout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .estimator import EstimatorLinearization

__all__ = ["LoopLinearization", "LoopPoint", "OperatingPoints"]


@dataclass(frozen=True, eq=False)
class OperatingPoints:
    """Loop states along a run, the points to linearize at.

    Attributes
    ----------
    k
        Sample indices (p,).
    time
        t_k (p,) [s].
    states
        s_k (p, n_s), layout of :attr:`.loop.SampledLoop.blocks`.
    noise
        Measurement noise n_k (p, 6+n) [m, rad] held in the map.
    source
        ``"harness run"`` or ``"noise-free run"``.
    """

    k: np.ndarray
    time: np.ndarray
    states: np.ndarray
    noise: np.ndarray
    source: str


@dataclass(frozen=True, eq=False)
class LoopPoint:
    """The sampled loop linearized at one sample of a run.

    Attributes
    ----------
    k
        Sample index; the map is from t_k to t_{k+1}.
    time
        t_k [s].
    state
        The operating point s_k (n_s,).
    noise
        The noise sample n_k held in the map (6+n,) [m, rad].
    A
        ∂F_k/∂s (n_s, n_s).
    eigenvalues
        Of A, sorted by modulus, largest first (n_s,).
    estimator
        The frozen EKF (gain and poles) used at this point, or None (exact state).
    """

    k: int
    time: float
    state: np.ndarray
    noise: np.ndarray
    A: np.ndarray
    eigenvalues: np.ndarray
    estimator: EstimatorLinearization | None

    @property
    def spectral_radius(self) -> float:
        """ρ(A) = max |λ| [-]."""
        return float(np.abs(self.eigenvalues).max())


@dataclass(frozen=True, eq=False)
class LoopLinearization:
    """The sampled loop linearized at points along a run.

    Attributes
    ----------
    labels
        Name of each loop state (n_s,) (``xi.x``, ``thrust.T1``, ``x_hat.zeta.u``, …).
    points
        :class:`LoopPoint` per linearization point.
    source
        What the operating points are (:attr:`OperatingPoints.source`).
    """

    labels: tuple[str, ...]
    points: tuple[LoopPoint, ...]
    source: str = ""

    @property
    def time(self) -> np.ndarray:
        """t_k of the points (p,) [s]."""
        return np.array([p.time for p in self.points])

    @property
    def spectral_radius(self) -> np.ndarray:
        """ρ(A_k) per point (p,) [-]."""
        return np.array([p.spectral_radius for p in self.points])

    @property
    def max_spectral_radius(self) -> float:
        """The largest ρ(A_k) along the run [-]."""
        return float(self.spectral_radius.max())

    def dominant_block(self, point: LoopPoint) -> str:
        """The state with the largest share in the eigenvector of the largest |λ| at ``point``."""
        w, v = np.linalg.eig(point.A)
        j = int(np.argmax(np.abs(w)))
        return self.labels[int(np.argmax(np.abs(v[:, j])))]
