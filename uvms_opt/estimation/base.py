"""The estimator contract: a state estimate from measurements and applied forces.

One control period Δt of an estimator: :meth:`Estimator.predict` over the
period with the generalized force that was applied during it, then
:meth:`Estimator.correct` with the measurement that arrives at its end
(``None`` when it does not arrive: the estimate is the prediction).

What a loop must respect (:meth:`uvms_opt.sim.Method.run` does):

* at k = 0 only :meth:`~Estimator.correct` with z_0 (nothing was applied
  yet; the EKF of :func:`uvms_opt.sim.build_method` starts at ξ̂ = z_0,
  ζ̂ = 0, so the correction keeps it there); from k = 1 on,
  :meth:`~Estimator.step` with z_k (or None) and the τ the *allocator*
  realized over the past period (``AllocationResult.tau``), not the
  controller's u_c;
* one call per control period of length ``dt``, in time order.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

__all__ = ["Estimator", "StateEstimate"]


@dataclass(frozen=True, eq=False)
class StateEstimate:
    """An estimate of the UVMS state.

    Attributes
    ----------
    xi
        Generalized position ξ̂ (6+n,) [m, rad].
    zeta
        Velocity ζ̂ (6+n,) [m/s, rad/s], body frame for the vehicle.
    covariance
        Error covariance of the estimator's state, or None (exact state).
    disturbance
        Lumped-disturbance estimate (6+n,) [N, N·m] when the estimator carries
        one (the H∞-EKF's augmented state), else None.
    corrected
        False when the last step had no measurement (prediction only).
    """

    xi: np.ndarray
    zeta: np.ndarray
    covariance: np.ndarray | None = None
    disturbance: np.ndarray | None = None
    corrected: bool = True


class Estimator(ABC):
    """Recursive state estimator of a UVMS sampled at the control period."""

    @abstractmethod
    def reset(self, xi: np.ndarray, zeta: np.ndarray) -> None:
        """Restart from the state (ξ, ζ) with the initial covariance."""

    @abstractmethod
    def predict(self, tau: np.ndarray) -> None:
        """Propagate over one period with the applied generalized force τ (6+n,) [N, N·m]."""

    @abstractmethod
    def correct(self, z: np.ndarray | None) -> StateEstimate:
        """Fuse the measurement z = ξ + noise (6+n,), or skip it (None); return the estimate."""

    @property
    @abstractmethod
    def estimate(self) -> StateEstimate:
        """The current estimate."""

    def step(self, z: np.ndarray | None, tau: np.ndarray) -> StateEstimate:
        """:meth:`predict` with τ applied over the past period, then :meth:`correct` with z."""
        self.predict(tau)
        return self.correct(z)
