"""Hard constraints of the hierarchical QP as objects (:class:`Limit`), one module per limit.

A limit returns, for a planning step, box bounds and/or rows on the velocity ζ
(:meth:`Limit.compute_qp_inequalities` → :class:`Constraint`); docs/model.md §8.
"""

from .actuator import ActuatorLimit
from .depth import DepthLimit
from .joint import JointLimit
from .limit import Constraint, Limit
from .pitch import PitchLimit
from .velocity import DEFAULT_V_MAX, VelocityLimit, default_v_max

__all__ = [
    "DEFAULT_V_MAX",
    "ActuatorLimit",
    "Constraint",
    "DepthLimit",
    "JointLimit",
    "Limit",
    "PitchLimit",
    "VelocityLimit",
    "default_v_max",
]
