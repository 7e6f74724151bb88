"""Observing a run: what each period computed (:class:`Period`) and the hooks that see it.

:meth:`uvms_opt.sim.Method.run` calls an :class:`Observer`'s hooks; observers
read what the loop computed instead of patching the library (docs/own_loop.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..allocation.base import AllocationResult
from ..control.base import ControlOutput, Reference
from ..estimation.base import StateEstimate
from ..exceptions import ParameterError

if TYPE_CHECKING:
    from .method import Method
    from .result import SimulationResult

__all__ = ["Observer", "Period", "as_observer"]


@dataclass(frozen=True, eq=False)
class Period:
    """What one control period computed, handed to the observers.

    Attributes
    ----------
    k, t
        Sample index and t_k = k Δt [s].
    xi, zeta
        The true state at t_k (6+n,) (the plant's; read only).
    z
        The measurement z_k (6+n,), or None (lost).
    estimate
        What the controller was given (the estimator's, or the true state).
    reference
        The reference at t_k (planned ξ_d, ζ_d, ζ̇_d and the end-effector's).
    planner_status
        The reference source's status of the sample.
    control
        The controller's output (u_c, u, δ̂, errors).
    allocation
        The allocator's result (F_td, τ, saturation, status).
    tau_prev
        τ applied over [t_k−1, t_k] (6+n,) [N, N·m]: the controller's and the
        estimator's input (zeros at k = 0).
    delta_prev
        The disturbance estimate δ̂ of the period before (6+n,) [N, N·m]: the
        reference source's input (zeros at k = 0).
    """

    k: int
    t: float
    xi: np.ndarray
    zeta: np.ndarray
    z: np.ndarray | None
    estimate: StateEstimate
    reference: Reference
    planner_status: str
    control: ControlOutput
    allocation: AllocationResult
    tau_prev: np.ndarray
    delta_prev: np.ndarray


class Observer:
    """Watches a run: :meth:`Method.run` calls these hooks; each is a no-op here.

    Subclass and override what you need. Any callable ``f(period)`` passed to
    :meth:`Method.run` is an observer too (its :meth:`period` hook). An
    observer must not change the arrays it is handed, nor the components'
    state other than through their own observation hooks (such as
    ``HierarchicalPlanner.observer``); reading them (and calling methods that
    only read, such as ``QPAllocator.build_problem``) leaves the run
    bit-identical.
    """

    def start(self, method: Method) -> None:
        """Before the first period, with the assembled method."""

    def before_allocation(self, k: int, t: float, u_c: np.ndarray) -> None:
        """Each period, after the controller and before the allocator.

        The allocator's next call changes what it keeps between calls: what it
        is about to solve can be read here (``QPAllocator.build_problem(u_c, t)``).
        """

    def period(self, period: Period) -> None:
        """Each period, after the allocation and before the plant's step."""

    def finish(self, result: SimulationResult) -> None:
        """After the run, with its result."""


class _Callback(Observer):
    def __init__(self, f: Callable[[Period], object]) -> None:
        self.f = f

    def period(self, period: Period) -> None:
        self.f(period)


def as_observer(o: Observer | Callable[[Period], object]) -> Observer:
    """``o`` as an :class:`Observer` (a callable becomes its :meth:`~Observer.period` hook)."""
    if isinstance(o, Observer):
        return o
    if callable(o):
        return _Callback(o)
    raise ParameterError("observers", f"expected an Observer or a callable, got {o!r}")
