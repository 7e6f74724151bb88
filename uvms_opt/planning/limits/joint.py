"""Joint limits of the hierarchical QP, in velocity-damper form."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...model.uvms import UVMSModel
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["JointLimit"]


class JointLimit(Limit):
    r"""``−γ (q − q_min − m) ≤ Δt q̇ ≤ γ (q_max − m − q)``: joint limits as a velocity damper.

    With γ = 1 the next configuration ``q + Δt q̇`` lands at most on the margin
    m inside the limits; γ < 1 approaches it geometrically. Beyond the
    margin the bounds contradict each other (lb > ub) and the minimal
    relaxation decides (docs/model.md §8).

    Parameters
    ----------
    model
        Its joints' limits [rad].
    margin
        m ≥ 0 [rad].
    gain
        γ ∈ (0, 1].
    """

    name = "joints"

    def __init__(self, model: UVMSModel, margin: float = float(np.radians(5.0)),
                 gain: float = 0.5) -> None:  # fmt: skip
        if not margin >= 0.0:
            raise ParameterError("joint_margin", f"must be >= 0, got {margin}")
        if not 0.0 < gain <= 1.0:
            raise ParameterError("joint_gain", f"must be in (0, 1], got {gain}")
        joints = model.params.manipulator.joints
        self.q_lower = np.array([j.lower for j in joints])
        self.q_upper = np.array([j.upper for j in joints])
        self.margin = float(margin)
        self.gain = float(gain)
        self._first = model.n_dof - len(joints)  # 6: the joints follow the vehicle in ζ
        self._inf = np.full(model.n_dof, np.inf)

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """The damper bounds on q̇ (±inf on the vehicle's coordinates)."""
        q, g, m, dt = step.xi[self._first :], self.gain, self.margin, step.dt
        ub = self._inf.copy()
        lb = -self._inf
        ub[self._first :] = g * (self.q_upper - m - q) / dt
        lb[self._first :] = -g * (q - self.q_lower - m) / dt
        return Constraint(lb, ub)
