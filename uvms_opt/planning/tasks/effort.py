"""The one-step actuator effort of the HQP: the step's forces relative to their bounds."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["EffortTask"]


class EffortTask(QPTask):
    r"""``‖diag(1/F_s) B⁺ τ(ζ)‖²``: the predicted actuator effort of the step.

    ``τ(ζ) = M*(ζ − ζ_prev)/Δt + n*(ξ, ζ_prev) − δ̂`` is affine in ζ, so the
    objective is exact: ``A = E``, ``b = −e`` of the step's
    :class:`~.step.ForceMap`. It sees the configuration only through Δt and
    mostly penalizes acceleration (M*/Δt); the static effort is
    :class:`~.effort_gradient.EffortGradientTask`'s (docs/model.md §8, *Energy*).
    The residual is in fractions of the bounds.
    """

    name = "effort"

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = E`` (5+n, n_v) on the variables, ``b = −e`` (5+n,)."""
        f = step.forces()
        return Objective(f.E, -f.e, True)
