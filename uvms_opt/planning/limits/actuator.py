"""Actuator feasibility of the hierarchical QP: the step's forces within the bounds."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...model.uvms import UVMSModel
from ..tasks.holding import HoldingTask
from ..tasks.step import actuator_scaling
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["ActuatorLimit"]


class ActuatorLimit(Limit):
    r"""``F(ζ) = B⁺ τ(ζ)`` within ``±(1 − μ_a)`` of the bounds, rows in fractions of the bounds.

    ``τ(ζ) = M*(ζ − ζ_prev)/Δt + n*(ξ, ζ_prev) − δ̂`` (δ̂ the controller's
    disturbance estimate, zero offline) is affine in ζ
    (:meth:`~uvms_opt.planning.tasks.StepContext.forces`: ``F/F_s = E ζ + e``);
    B⁺ drops τ's roll component (not realizable). Rows ``[E; −E] ζ ≤ [u − e;
    e − l]`` labelled ``"<input> upper"``, ``"<input> lower"``.

    A row whose *holding* force ``B⁺(n* − δ̂)`` (the force at ζ = ζ_prev) is
    already beyond its bound is widened to that force plus ``headroom`` (a
    fraction of the bound) and reported as ``"<row> (holding)"``: the plan may
    not make it much worse, but it is not asked to bring it back by
    accelerating either — the minimal relaxation would otherwise trade the
    path for thrust that no motion can give — and it keeps room to accelerate
    along the path (docs/model.md §8, docs/results.md).

    With ``holding``, the rows also carry the holding force's change over the
    step, ``Δt ∂F_h/∂ξ J_ξ⁻¹ ζ`` (:meth:`~uvms_opt.planning.tasks.HoldingTask.force_rate`,
    computed once per step for both), so no step moves the holding force
    past a bound.

    Parameters
    ----------
    model
        The nominal UVMS (B⁺, the bounds, M*, n*).
    margin
        μ_a ∈ [0, 1): the fraction of each bound kept free (0.1: ±54 N, ±2.7 N·m).
    headroom
        ∈ [0, 1]: the widening beyond a holding force past its bound.
    holding
        The holding task whose force change the rows carry, or None.
    """

    name = "actuators"

    def __init__(
        self,
        model: UVMSModel,
        margin: float = 0.1,
        headroom: float = 0.1,
        holding: HoldingTask | None = None,
    ) -> None:
        if not 0.0 <= margin < 1.0:
            raise ParameterError("actuator_margin", f"must be in [0, 1), got {margin}")
        if not 0.0 <= headroom <= 1.0:
            raise ParameterError("holding_headroom", f"must be in [0, 1], got {headroom}")
        self.margin = float(margin)
        self.headroom = float(headroom)
        self.holding = holding
        self.scaling = actuator_scaling(model)
        self.f_upper = self.scaling.mid + (1.0 - self.margin)
        self.f_lower = self.scaling.mid - (1.0 - self.margin)
        th = model.thrusters
        inputs = [f"T{i + 1}" for i in range(th.n_thrusters)] + [
            f"tau_m{i + 1}" for i in range(th.n_joints)
        ]
        self.labels = tuple([f"{name} upper" for name in inputs]
                            + [f"{name} lower" for name in inputs])  # fmt: skip

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """The rows ``[E; −E] ζ ≤ [u − e; e − l]`` (2(5+n), n_v) and the widened rows."""
        f = step.forces()
        hold = f.hold
        upper = np.where(hold > self.f_upper, hold + self.headroom, self.f_upper)
        lower = np.where(hold < self.f_lower, hold - self.headroom, self.f_lower)
        G = np.concatenate((f.E, -f.E))
        h = np.concatenate((upper - f.e, f.e - lower))
        m = f.E.shape[0]
        if self.holding is not None:  # the holding force moves with the configuration
            rate = self.holding.force_rate(step)[0][:, step.variables]
            d = (step.dt / self.scaling.half)[:, None] * rate
            G[:m] += d
            G[m:] -= d
        return Constraint(G=G, h=h, labels=self.labels, widened=self._widened(step),
                          on_variables=True)  # fmt: skip

    def _widened(self, step: StepContext) -> tuple[str, ...]:
        """Rows whose holding force ``B⁺(n* − δ̂)`` is beyond its bound."""
        held = self.scaling.B_scaled @ (step.bias_forces - step.delta_hat)
        above, below = held > self.f_upper, held < self.f_lower
        if not (above.any() or below.any()):
            return ()
        m = held.shape[0]
        up, low = self.labels[:m], self.labels[m : 2 * m]
        return tuple(f"{up[i]} (holding)" for i in np.flatnonzero(above)) + tuple(
            f"{low[i]} (holding)" for i in np.flatnonzero(below)
        )
