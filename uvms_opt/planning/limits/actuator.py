"""Actuator feasibility of the hierarchical QP: the step's forces within the bounds."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ...exceptions import ParameterError
from ...model.uvms import UVMSModel
from ..tasks.holding import HoldingTask
from ..tasks.step import ForceMap, _force_map, actuator_scaling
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
        if step.has_forces:
            f = step.forces()
            G, h, wide, n_wide = _rows(f.E, f.e, f.hold, self.f_lower, self.f_upper, self.headroom)
        else:  # the force map and the rows in one compiled call
            E, e, hold, G, h, wide, n_wide = _forces_and_rows(
                step.variables, step.mass_matrix, step.bias_forces, step.zeta_prev,
                step.delta_hat, self.scaling.B_scaled, step.dt, self.f_lower, self.f_upper,
                self.headroom,
            )  # fmt: skip
            step.keep_forces(ForceMap(E, e, hold))
        if self.holding is not None:  # the holding force moves with the configuration
            m = G.shape[0] // 2
            rate = self.holding.force_rate(step)[0][:, step.variables]
            d = (step.dt / self.scaling.half)[:, None] * rate
            G[:m] += d
            G[m:] -= d
        if n_wide:
            widened = tuple(f"{self.labels[i]} (holding)" for i in np.flatnonzero(wide))
            return Constraint(None, None, G, h, self.labels, widened, True)
        return Constraint(None, None, G, h, self.labels, (), True)


@njit(cache=True)
def _rows(
    E: np.ndarray,
    e: np.ndarray,
    hold: np.ndarray,
    f_lower: np.ndarray,
    f_upper: np.ndarray,
    headroom: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """``[E; −E] ≤ [u − e; e − l]`` with u, l widened where the holding force is beyond them.

    Returns G (2m, n_v), h (2m,), which rows were widened (2m,) and how many.
    """
    m, n = E.shape
    G = np.empty((2 * m, n))
    h = np.empty(2 * m)
    wide = np.zeros(2 * m, dtype=np.bool_)
    count = 0
    for i in range(m):
        upper = f_upper[i]
        lower = f_lower[i]
        if hold[i] > upper:
            upper = hold[i] + headroom
            wide[i] = True
            count += 1
        if hold[i] < lower:
            lower = hold[i] - headroom
            wide[m + i] = True
            count += 1
        for j in range(n):
            G[i, j] = E[i, j]
            G[m + i, j] = -E[i, j]
        h[i] = upper - e[i]
        h[m + i] = e[i] - lower
    return G, h, wide, count


@njit(cache=True)
def _forces_and_rows(
    index: np.ndarray,
    M: np.ndarray,
    bias: np.ndarray,
    zeta_prev: np.ndarray,
    delta: np.ndarray,
    b_scaled: np.ndarray,
    dt: float,
    f_lower: np.ndarray,
    f_upper: np.ndarray,
    headroom: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The step's force map (E, e, hold) and :func:`_rows` of it, in one call."""
    E, e, hold = _force_map(index, M, bias, zeta_prev, delta, b_scaled, dt)
    G, h, wide, count = _rows(E, e, hold, f_lower, f_upper, headroom)
    return E, e, hold, G, h, wide, count
