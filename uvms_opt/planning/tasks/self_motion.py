"""The self-motion term of (7): the velocity damped in the null space by α(t) K_ζ."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...validation import gain_vector
from ..schedules import AlphaSchedule
from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["SelfMotionTask"]


class SelfMotionTask(QPTask):
    r"""The self-motion term ``−α(t) K_ζ ζ`` of (7): damps the velocity in the null space.

    It is the gradient of ``−½ α ζᵀ K_ζ ζ``; the closed form resolves it
    implicitly (docs/model.md §8). As a task of its own its objective is
    ``½ α(t) ζᵀ K_ζ ζ`` (``A = √α K_ζ^{1/2}``, ``b = 0``); the shipped HQP stacks
    put it into the regularization in the metric Q instead
    (:class:`~.regularization.RegularizationTask`).

    Parameters
    ----------
    K_zeta
        Diagonal (6+n,) ≥ 0 (Table 5).
    schedule
        α(t) of (8).
    """

    name = "self_motion"

    def __init__(self, K_zeta: object, schedule: AlphaSchedule) -> None:
        k = np.asarray(K_zeta, dtype=float)
        if k.ndim != 1:
            raise ParameterError(
                "K_zeta", f"expected one gain per velocity (6+n,), got shape {k.shape}"
            )
        self.K_zeta = gain_vector(k, k.shape[0], "K_zeta")
        self.schedule = schedule

    def damping(self, t: float) -> np.ndarray:
        """α(t) K_ζ, the diagonal (6+n,) of the damping at time t [s]."""
        return float(self.schedule(t)) * self.K_zeta

    def sqrt_alpha(self, t: float) -> float:
        """√α(t) (α ≥ 0 for the schedule of (8) as read in docs/model.md §8)."""
        return float(np.sqrt(float(self.schedule(t))))

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = √α(t) diag(K_ζ^{1/2})`` (6+n, 6+n), ``b = 0``."""
        a = np.diag(self.sqrt_alpha(step.t) * np.sqrt(self.K_zeta))
        return Objective(a, np.zeros(a.shape[0]))
