"""A depth limit of the hierarchical QP: z in NED within [z_min, z_max] by a velocity damper."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ParameterError
from ...model.rotations import rzyx
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["DepthLimit"]


class DepthLimit(Limit):
    r"""``−γ (z − z_min) ≤ Δt ż ≤ γ (z_max − z)`` with ``ż = (R(Θ) ν1)_z``.

    z is the vehicle's depth in NED [m] (down positive), ``R(Θ)`` the body to
    NED rotation of (1), ν1 = [u, v, w]: two rows over ζ. As for the pitch
    limit, from outside the band only moving further out is forbidden.

    Parameters
    ----------
    z_min, z_max
        The band [m], z_min < z_max.
    gain
        γ ∈ (0, 1].
    """

    name = "depth"

    def __init__(self, z_min: float, z_max: float, gain: float = 0.5) -> None:
        if not z_min < z_max:
            raise ParameterError("z_max", f"must be > z_min = {z_min}, got {z_max}")
        if not 0.0 < gain <= 1.0:
            raise ParameterError("gain", f"must be in (0, 1], got {gain}")
        self.z_min, self.z_max, self.gain = float(z_min), float(z_max), float(gain)

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """Rows ``±(R(Θ)[2, :]) ν1 ≤ max(γ (bound distance)/Δt, 0)``."""
        xi = step.xi
        G = np.zeros((2, step.size))
        G[0, :3] = rzyx(xi[3], xi[4], xi[5])[2]  # ż = third row of R(Θ) times ν1
        G[1, :3] = -G[0, :3]
        h = np.array([max(self.gain * (self.z_max - xi[2]) / step.dt, 0.0),
                      max(self.gain * (xi[2] - self.z_min) / step.dt, 0.0)])  # fmt: skip
        return Constraint(G=G, h=h, labels=("depth upper", "depth lower"))
