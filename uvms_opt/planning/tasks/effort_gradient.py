"""A gradient task of the hierarchical QP: steepest descent of the static holding effort."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...model.kinematics import state_transform_inverse
from ...model.uvms import UVMSModel
from .step import actuator_scaling
from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["EffortGradientTask", "forward_jacobian"]

GRADIENT_STEP = 1e-6
"""Forward-difference step in ξ of the energy tasks [m, rad]."""


def forward_jacobian(
    fun: Callable[[np.ndarray], np.ndarray], xi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(f(ξ) (k,), ∂f/∂ξ (k, 6+n)) by forward differences of step :data:`GRADIENT_STEP`."""
    f0 = fun(xi)
    d = np.empty((f0.shape[0], xi.shape[0]))
    for j in range(xi.shape[0]):
        x = xi.copy()
        x[j] += GRADIENT_STEP
        d[:, j] = (fun(x) - f0) / GRADIENT_STEP
    return f0, d


class EffortGradientTask(QPTask):
    r"""``ζ = −k_g J_ξ^{-T} ∇_ξ c`` on the variables: steepest descent of the static effort.

    ``c(ξ) = ‖diag(1/F_s) B⁺ (g*(ξ) − δ̂)‖²`` is the normalized holding effort
    at rest (:meth:`static_effort`), ∇ by forward differences; ``ċ = ∇cᵀ J_ξ⁻¹ ζ``.
    It treats δ̂ as a generalized force that does not move with the
    configuration (the holding task does not: :class:`~.holding.HoldingTask`).
    Rows: the identity on the variables.

    Parameters
    ----------
    model
        The nominal UVMS (its restoring forces, B⁺ and bounds).
    gain
        k_g ≥ 0 [1/s].
    """

    name = "effort_gradient"

    def __init__(self, model: UVMSModel, gain: float = 1.0) -> None:
        if not gain >= 0.0:
            raise ParameterError("gradient_gain", f"must be >= 0, got {gain}")
        self.gain = float(gain)
        self._restoring = model.with_options(damping=False, lift=False)
        self._b_scaled = actuator_scaling(model).B_scaled
        self._zero = np.zeros(model.n_dof)
        self._zero.setflags(write=False)

    def static_effort(self, xi: np.ndarray, delta_hat: np.ndarray | None = None) -> float:
        """c(ξ) = ‖diag(1/F_s) B^+ (g*(ξ) − δ̂)‖², the normalized holding effort at rest."""
        dh = self._zero if delta_hat is None else delta_hat
        f = self._b_scaled @ (self._restoring.bias_forces(xi, self._zero) - dh)
        return float(f @ f)

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = I`` on the variables, ``b = −k_g (J_ξ^{-T} ∇c)`` there."""
        xi, dh, v = step.xi, step.delta_hat, step.variables
        _, grad = forward_jacobian(lambda x: np.array([self.static_effort(x, dh)]), xi)
        g_zeta = state_transform_inverse(xi).T @ grad[0]  # ċ = ∇cᵀ J_ξ^{-1} ζ
        return Objective(np.eye(v.shape[0]), -self.gain * g_zeta[v], True)
