"""Velocity bounds of the hierarchical QP: ``|ζ_i| ≤ v_max,i``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import DimensionError, ParameterError
from .limit import Constraint, Limit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["DEFAULT_V_MAX", "VelocityLimit", "default_v_max"]

_VEHICLE_V_MAX = (1.0, 1.0, 1.0, 0.5, 0.5, 0.5)  # [m/s] for u, v, w; [rad/s] for p, q, r
_JOINT_V_MAX = 1.0  # [rad/s] for each q̇_i

DEFAULT_V_MAX = (*_VEHICLE_V_MAX, *(_JOINT_V_MAX,) * 3)
"""The shipped bounds [m/s, rad/s] for ζ = [u, v, w, p, q, r, q̇1, q̇2, q̇3] (the paper's
3-joint arm; :func:`default_v_max` for another)."""


def default_v_max(n_joints: int) -> np.ndarray:
    """The shipped bounds for n joints, shape (6+n,): 1 m/s, 0.5 rad/s, 1 rad/s per joint."""
    if isinstance(n_joints, bool) or not isinstance(n_joints, int) or n_joints < 0:
        raise ParameterError("n_joints", f"expected an integer >= 0, got {n_joints!r}")
    return np.array((*_VEHICLE_V_MAX, *(_JOINT_V_MAX,) * n_joints))


class VelocityLimit(Limit):
    """``−v_max ≤ ζ ≤ v_max``.

    Parameters
    ----------
    v_max
        Bounds (6+n,) > 0 [m/s, rad/s]; None (default): :func:`default_v_max`
        for the step's size.
    """

    name = "velocity"

    def __init__(self, v_max: object = None) -> None:
        self._boxes: dict[int, Constraint] = {}
        self.v_max: np.ndarray | None = None
        if v_max is None:
            return
        v = np.asarray(v_max, dtype=float)
        if v.ndim != 1 or not np.all(v > 0.0):
            raise ParameterError("v_max", "expected a vector of positive bounds")
        self.v_max = v
        self._boxes[v.shape[0]] = _box(v)

    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        """The box ``±v_max``."""
        box = self._boxes.get(step.size)
        if box is not None:
            return box
        if self.v_max is not None:
            raise DimensionError("v_max", (step.size,), self.v_max.shape)
        box = self._boxes[step.size] = _box(default_v_max(step.size - 6))
        return box


def _box(v: np.ndarray) -> Constraint:
    lb, ub = -v, v.copy()
    lb.setflags(write=False)
    ub.setflags(write=False)
    return Constraint(lb, ub)
