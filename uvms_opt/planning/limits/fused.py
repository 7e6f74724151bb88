"""The shipped limits of one step in one compiled call: the same numbers as one by one.

The planner's hot path. A planner whose limits are the shipped ones —
:class:`~.velocity.VelocityLimit`, :class:`~.joint.JointLimit`,
:class:`~.pitch.PitchLimit`, :class:`~.actuator.ActuatorLimit` without a
holding task, at most one of each, of exactly these classes — evaluates them
with :func:`fuse_limits`' :class:`FusedLimits`: the box intersected on the
variables and the actuator rows, bit for bit what
:func:`~uvms_opt.planning.hqp.stack.build_task_stack` makes of their
:class:`~.limit.Constraint` objects one by one (the same compiled expressions;
max and min are exact), without the per-limit calls and checks. Any other
list of limits (a subclass, a user's limit, the holding force's rows) takes
the general path.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..tasks.step import ForceMap, _force_map
from .actuator import ActuatorLimit, _rows
from .joint import JointLimit
from .limit import Limit
from .pitch import _THETA, PitchLimit
from .velocity import VelocityLimit

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["FusedLimits", "fuse_limits"]

_NO_VECTOR = np.zeros(0)
_NO_MATRIX = np.zeros((0, 0))
_NO_INDEX = np.zeros(0, dtype=np.int64)


class FusedLimits:
    """The shipped limits of a planner, evaluated in one compiled call (:func:`fuse_limits`).

    Attributes
    ----------
    limits
        The limits it stands for, in their order.
    """

    def __init__(
        self,
        limits: tuple[Limit, ...],
        velocity: VelocityLimit | None,
        joint: JointLimit | None,
        pitch: PitchLimit | None,
        actuator: ActuatorLimit | None,
    ) -> None:
        self.limits = limits
        self._velocity = velocity
        self._joint = joint
        self._pitch = pitch
        self._actuator = actuator
        self._boxes = (velocity is not None) + (joint is not None) + (pitch is not None)

    def evaluate(
        self, step: StepContext
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
        """``lb, ub`` (n_v,), ``G`` (m, n_v), ``h`` (m,), the row labels and the widened rows."""
        idx = step.variables
        xi = step.xi
        v_lb = v_ub = _NO_VECTOR
        if self._velocity is not None:
            box = self._velocity.compute_qp_inequalities(step)  # checks v_max's size
            if box.lb is not None and box.ub is not None:
                v_lb, v_ub = box.lb, box.ub
        j = self._joint
        p = self._pitch
        a = self._actuator
        if a is not None:
            M, bias = step.mass_matrix, step.bias_forces
        else:
            M, bias = _NO_MATRIX, _NO_VECTOR
        lb, ub, E, e, hold, G, h, wide, n_wide = _fused(
            idx, xi, step.dt, self._boxes, v_lb, v_ub,
            j.q_lower if j is not None else _NO_VECTOR,
            j.q_upper if j is not None else _NO_VECTOR,
            j.margin if j is not None else 0.0, j.gain if j is not None else 0.0,
            j._first if j is not None else -1,
            p is not None, p.limit if p is not None else 0.0, p.gain if p is not None else 0.0,
            M, bias, step.zeta_prev, step.delta_hat,
            a.scaling.B_scaled if a is not None else _NO_MATRIX,
            a.f_lower if a is not None else _NO_VECTOR,
            a.f_upper if a is not None else _NO_VECTOR,
            a.headroom if a is not None else 0.0,
        )  # fmt: skip
        if a is None:
            return lb, ub, G, h, (), ()
        if not step.has_forces:
            step.keep_forces(ForceMap(E, e, hold))
        if n_wide:
            labels = a.labels
            return lb, ub, G, h, labels, tuple(f"{labels[i]} (holding)"
                                               for i in np.flatnonzero(wide))  # fmt: skip
        return lb, ub, G, h, a.labels, ()


def fuse_limits(limits: Sequence[Limit], size: int) -> FusedLimits | None:
    """:class:`FusedLimits` for ``limits`` if they are shipped ones it stands for, else None.

    At most one each of exactly :class:`~.velocity.VelocityLimit` (its
    ``v_max`` None or of size ``size``), :class:`~.joint.JointLimit` (on the
    coordinates after the vehicle's six), :class:`~.pitch.PitchLimit` and
    :class:`~.actuator.ActuatorLimit` without a holding task.
    """
    found: dict[type, Limit] = {}
    for limit in limits:
        kind = type(limit)
        if kind not in (VelocityLimit, JointLimit, PitchLimit, ActuatorLimit) or kind in found:
            return None
        found[kind] = limit
    velocity = found.get(VelocityLimit)
    joint = found.get(JointLimit)
    pitch = found.get(PitchLimit)
    actuator = found.get(ActuatorLimit)
    if isinstance(velocity, VelocityLimit) and velocity.v_max is not None:
        if velocity.v_max.shape != (size,):
            return None
    if isinstance(joint, JointLimit) and joint._first + joint.q_lower.shape[0] != size:
        return None
    if isinstance(actuator, ActuatorLimit) and actuator.holding is not None:
        return None
    if size <= _THETA:
        return None
    return FusedLimits(tuple(limits), velocity if isinstance(velocity, VelocityLimit) else None,
                       joint if isinstance(joint, JointLimit) else None,
                       pitch if isinstance(pitch, PitchLimit) else None,
                       actuator if isinstance(actuator, ActuatorLimit) else None)  # fmt: skip


@njit(cache=True)
def _fused(
    index: np.ndarray,
    xi: np.ndarray,
    dt: float,
    boxes: int,
    v_lb: np.ndarray,
    v_ub: np.ndarray,
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    margin: float,
    gain: float,
    first: int,
    pitch: bool,
    pitch_limit: float,
    pitch_gain: float,
    M: np.ndarray,
    bias: np.ndarray,
    zeta_prev: np.ndarray,
    delta: np.ndarray,
    b_scaled: np.ndarray,
    f_lower: np.ndarray,
    f_upper: np.ndarray,
    headroom: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
           np.ndarray, int]:  # fmt: skip
    """The box on the variables and the actuator rows (:func:`~.actuator._forces_and_rows`).

    The box: ±v_max, the joint dampers of :func:`~.joint._damper_bounds`, the
    pitch bounds of :class:`~.pitch.PitchLimit`, intersected; ∓inf with none.
    """
    size = xi.shape[0]
    n = index.shape[0]
    lb = np.full(size, -np.inf)
    ub = np.full(size, np.inf)
    if v_lb.shape[0] > 0:
        for i in range(size):
            lb[i] = v_lb[i]
            ub[i] = v_ub[i]
    if first >= 0:
        for j in range(q_lower.shape[0]):
            q = xi[first + j]
            upper = gain * (q_upper[j] - margin - q) / dt
            lower = -gain * (q - q_lower[j] - margin) / dt
            c = first + j
            ub[c] = upper if boxes == 1 else min(ub[c], upper)
            lb[c] = lower if boxes == 1 else max(lb[c], lower)
    if pitch:
        theta = xi[4]
        upper = max(pitch_gain * (pitch_limit - theta) / dt, 0.0)
        lower = min(-pitch_gain * (theta + pitch_limit) / dt, 0.0)
        ub[4] = upper if boxes == 1 else min(ub[4], upper)
        lb[4] = lower if boxes == 1 else max(lb[4], lower)
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        lo[i] = lb[index[i]]
        hi[i] = ub[index[i]]
    if M.shape[0] == 0:
        empty = np.zeros((0, n))
        none = np.zeros(0)
        return (lo, hi, empty, none, none, empty, none, np.zeros(0, dtype=np.bool_), 0)
    E, e, hold = _force_map(index, M, bias, zeta_prev, delta, b_scaled, dt)
    G, h, wide, count = _rows(E, e, hold, f_lower, f_upper, headroom)
    return lo, hi, E, e, hold, G, h, wide, count
