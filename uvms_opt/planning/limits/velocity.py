"""Velocity bounds of the hierarchical QP: ``|ζ_i| ≤ v_max,i``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import DimensionError, ParameterError
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["VelocityLimit"]

DEFAULT_V_MAX = (1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0)
"""The shipped bounds [m/s, rad/s] for ζ = [u, v, w, p, q, r, q̇1, q̇2, q̇3]."""


class VelocityLimit(Limit):
    """``−v_max ≤ ζ ≤ v_max``.

    Parameters
    ----------
    v_max
        Bounds (6+n,) > 0 [m/s, rad/s].
    """

    name = "velocity"

    def __init__(self, v_max: object = DEFAULT_V_MAX) -> None:
        v = np.asarray(v_max, dtype=float)
        if v.ndim != 1 or not np.all(v > 0.0):
            raise ParameterError("v_max", "expected a vector of positive bounds")
        self.v_max = v
        self._lb = -v
        self._ub = v.copy()
        self._lb.setflags(write=False)
        self._ub.setflags(write=False)
        self._box = Constraint(self._lb, self._ub)

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """The box ``±v_max``."""
        if self._ub.shape[0] != step.size:
            raise DimensionError("v_max", (step.size,), self._ub.shape)
        return self._box
