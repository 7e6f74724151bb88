"""Joint limits of the hierarchical QP, in velocity-damper form."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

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

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """The damper bounds on q̇ (±inf on the vehicle's coordinates)."""
        lb, ub = _damper_bounds(step.xi, self.q_lower, self.q_upper, self.margin, self.gain,
                                step.dt, self._first)  # fmt: skip
        return Constraint(lb, ub)


@njit(cache=True)
def _damper_bounds(
    xi: np.ndarray,
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    margin: float,
    gain: float,
    dt: float,
    first: int,
) -> tuple[np.ndarray, np.ndarray]:
    """lb, ub (6+n,): ``∓γ(q − q_lim ∓ m)/Δt`` on the joints, ∓inf elsewhere."""
    size = xi.shape[0]
    lb = np.full(size, -np.inf)
    ub = np.full(size, np.inf)
    for j in range(q_lower.shape[0]):
        q = xi[first + j]
        ub[first + j] = gain * (q_upper[j] - margin - q) / dt
        lb[first + j] = -gain * (q - q_lower[j] - margin) / dt
    return lb, ub
