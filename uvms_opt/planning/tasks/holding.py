"""The holding task of the hierarchical QP: toward the configuration that is cheapest to hold."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...model.kinematics import state_transform_inverse
from ...model.uvms import UVMSModel
from ..closed_form import RCOND
from .coordination import CoordinationTask
from .effort_gradient import forward_jacobian
from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["HoldingTask"]

LATERAL_ROWS = (2, 3)
"""ψ and q1 among η_s = [φ, θ, ψ, q1, q2] of (39): the anchor rows."""


class HoldingTask(QPTask):
    r"""A Gauss–Newton step toward the least holding force, payload included.

    The payload is a force at the end-effector, constant in NED,
    ``f_E = (J_{p,q}ᵀ)^+ δ̂_q`` from δ̂'s joint rows (:meth:`payload_force`), and
    the holding force of a configuration is
    ``F_h(ξ) = B⁺(g*(ξ) − J_p(ξ)ᵀ f_E − δ̂_rest)`` (:meth:`holding_force`) with
    the rest of δ̂ held. The task asks ``Ḟ_h = −F_h/T_h``:

    * rows ``W_h ∂F_h/∂ξ J_ξ⁻¹ ζ = −W_h F_h/T_h`` (W_h weighs the joint torques
      ``joint_weight`` times the thrusts; ∂ by forward differences);
    * Levenberg–Marquardt rows ``λ σ₁ ζ = 0`` on the variables (σ₁ the largest
      singular value of the rows above on the variables): the least holding
      force is not zero, so an undamped step runs to the velocity bounds;
    * with ``anchor``, the ψ and q1 rows of (39) times ``anchor_weight σ₁``,
      which keep the heading and the arm's swing the holding force barely sees.

    The holding force moves with the configuration over the step; an
    :class:`~uvms_opt.planning.limits.ActuatorLimit` given this task keeps it
    within the bounds (:meth:`force_rate`). docs/model.md §8, *Energy*.

    Parameters
    ----------
    model
        The nominal UVMS (restoring forces, J, B⁺).
    time
        T_h > 0 [s].
    joint_weight
        Weight of the joint torques against the thrusts [1/m] (20 = 60 N / 3 N·m).
    damping
        λ ≥ 0, relative to σ₁.
    anchor
        The coordination task whose ψ, q1 rows anchor the level, or None.
    anchor_weight
        Their weight relative to σ₁ (≥ 0; 0: no anchor rows).
    rcond
        Relative cut of the pseudo-inverse in :meth:`payload_force`.
    """

    name = "holding"

    def __init__(
        self,
        model: UVMSModel,
        time: float = 5.0,
        joint_weight: float = 20.0,
        damping: float = 0.3,
        anchor: CoordinationTask | None = None,
        anchor_weight: float = 1.0,
        rcond: float = RCOND,
    ) -> None:
        for name, value, ok in (
            ("holding_time", time, time > 0.0),
            ("holding_joint_weight", joint_weight, joint_weight > 0.0),
            ("holding_damping", damping, damping >= 0.0),
            ("holding_anchor", anchor_weight, anchor_weight >= 0.0),
        ):
            if not ok:
                raise ParameterError(name, f"out of range: {value}")
        self.model = model
        self.time = float(time)
        self.joint_weight = float(joint_weight)
        self.damping = float(damping)
        self.anchor = anchor
        self.anchor_weight = float(anchor_weight)
        self.rcond = float(rcond)
        th = model.thrusters
        self._rows = np.r_[np.ones(th.n_thrusters), np.full(th.n_joints, self.joint_weight)]
        self._restoring = model.with_options(damping=False, lift=False)
        self._zero = np.zeros(model.n_dof)
        self._zero.setflags(write=False)

    def payload_force(self, xi: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """f_E (3,) [N], NED: the end-effector force that explains δ̂'s joint rows.

        A payload is a force at the end-effector, constant in NED; on the
        joints it acts only through ``J_{p,q}ᵀ f_E`` (J_{p,q} the position rows
        and joint columns of J), so ``f_E = (J_{p,q}ᵀ)^+ δ̂_q``.
        """
        j_pq = self.model.jacobian(xi)[:3, 6:]
        return np.linalg.pinv(j_pq.T, rcond=self.rcond) @ delta_hat[6:]

    def holding_force(
        self, xi: np.ndarray, f_E: np.ndarray, rest: np.ndarray | None = None
    ) -> np.ndarray:
        """B⁺ (g*(ξ) − J_pᵀ(ξ) f_E − rest) (5+n,) [N, N·m]: the actuator force that holds ξ.

        ``f_E`` the end-effector force (:meth:`payload_force`), ``rest`` (6+n,)
        the part of δ̂ that does not move with the configuration (default 0).
        """
        tau = self._restoring.bias_forces(xi, self._zero)
        tau = tau - self.model.jacobian(xi)[:3].T @ f_E
        if rest is not None:
            tau = tau - rest
        return self.model.thrusters.B_pinv @ tau

    def force_rate(self, step: StepContext) -> tuple[np.ndarray, np.ndarray]:
        """``(∂F_h/∂ξ J_ξ⁻¹ (5+n, 6+n), −F_h/T_h (5+n,))``, unweighted, once per step.

        ``Ḟ_h = ∂F_h/∂ξ J_ξ⁻¹ ζ`` [N, N·m per s]; shared with the actuator limit.
        """
        return step.cached(("holding", id(self)), lambda: self._force_rate(step))

    def _force_rate(self, step: StepContext) -> tuple[np.ndarray, np.ndarray]:
        xi, delta_hat = step.xi, step.delta_hat
        f_E = self.payload_force(xi, delta_hat)
        rest = delta_hat - self.model.jacobian(xi)[:3].T @ f_E
        f0, d = forward_jacobian(lambda x: self.holding_force(x, f_E, rest), xi)
        return d @ state_transform_inverse(xi), -f0 / self.time

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """The weighted Gauss–Newton rows, then the anchor and damping rows."""
        v = step.variables
        a_full, b = self.force_rate(step)
        w = self._rows[:, None]
        a_h, b_h = w * a_full[:, v], w[:, 0] * b
        s1 = np.linalg.norm(a_h, 2)
        if self.anchor is not None and self.anchor_weight > 0.0:
            rows = list(LATERAL_ROWS)
            j_s, v_s = step.jacobian(self.anchor)[:, v], step.target(self.anchor)
            a_h = np.concatenate((a_h, self.anchor_weight * s1 * j_s[rows]))
            b_h = np.concatenate((b_h, self.anchor_weight * s1 * v_s[rows]))
        if self.damping > 0.0:
            a_h = np.concatenate((a_h, self.damping * s1 * np.eye(v.shape[0])))
            b_h = np.concatenate((b_h, np.zeros(v.shape[0])))
        return Objective(a_h, b_h, True)
