"""A pitch limit of the hierarchical QP: ``|θ| ≤ θ_max`` by a velocity damper."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["PitchLimit"]

_THETA = 4  # θ in ξ, and its rate q in ζ


class PitchLimit(Limit):
    r"""``−γ (θ + θ_max) ≤ Δt q ≤ γ (θ_max − θ)`` (θ̇ ≈ q at small roll).

    From outside the limit (an estimate can be) only moving further out is
    forbidden: each bound is clipped at zero, so the bounds never contradict.

    Parameters
    ----------
    limit
        θ_max ∈ (0, 1.5) [rad].
    gain
        γ ∈ (0, 1].
    """

    name = "pitch"

    def __init__(self, limit: float, gain: float = 0.5) -> None:
        if not 0.0 < limit < 1.5:
            raise ParameterError("pitch_limit", f"must be in (0, 1.5) [rad], got {limit}")
        if not 0.0 < gain <= 1.0:
            raise ParameterError("joint_gain", f"must be in (0, 1], got {gain}")
        self.limit = float(limit)
        self.gain = float(gain)

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """Bounds on the pitch rate q only (±inf elsewhere)."""
        theta, lim, dt = step.xi[_THETA], self.limit, step.dt
        ub = np.full(step.size, np.inf)
        lb = np.full(step.size, -np.inf)
        ub[_THETA] = max(self.gain * (lim - theta) / dt, 0.0)
        lb[_THETA] = min(-self.gain * (theta + lim) / dt, 0.0)
        return Constraint(lb, ub)
