r"""The δ̂-free solution of a step, kept across runs and reused when it is feasible.

The online HQP (docs/model.md §8, "Online steps reuse their δ̂-free
solution") plans each period from its own planned state (ξ_d, ζ_prev) at
time t, with the controller's disturbance estimate δ̂ in one place only when
its stack is *δ̂-free* (:func:`delta_free`): the actuator rows
:math:`l ≤ E ζ + e(δ̂) ≤ u` of
:class:`~uvms_opt.planning.limits.actuator.ActuatorLimit`. Every other level
and bound depends on (t, ξ_d, ζ_prev) alone.

Lexicographic optimality gives an exact shortcut. Let :math:`ζ_f` solve the
stack *without* the actuator rows. If :math:`ζ_f` satisfies the rows of this
δ̂, it solves the stack with them: each level's optimum over the smaller
feasible set cannot be lower than over the larger one, and :math:`ζ_f`
attains it while feasible, so every level keeps its optimal value and set
(the regularization level makes the last one a point). So a step computes
:math:`ζ_f` once per state (:class:`FreeSolutions`, keyed by the planner's
inputs and the exact bytes of t, ξ_d, ζ_prev), checks the rows of its δ̂
against it exactly (no tolerance), and solves the whole stack only when a row
would be violated or widened, or :math:`ζ_f`'s solve was not ``optimal``.

The draws of a campaign share the planner and its initial state, so their
planned states agree bit for bit until some draw's δ̂ makes a row bind: up to
there, every draw after the first reuses the first one's solutions. The
result does not depend on what the cache holds: :math:`ζ_f` of a state is the
same numbers whoever computed it, and a step's ζ_d is either :math:`ζ_f`
(rows feasible) or the whole stack's solution (not), in every process.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..limits.actuator import _forces_and_rows
from ..limits.fused import FusedLimits
from ..tasks import EndEffectorTask, RegularizationTask, RollTask
from ..tasks.coordination import ClosedFormCoordinationTask, CoordinationTask

if TYPE_CHECKING:
    from ...model.configuration import Configuration
    from .planner import HierarchicalPlanner
    from .solve import HQPResult

__all__ = ["FreeSolutions", "delta_free"]

_DELTA_FREE_TASKS = frozenset(
    {EndEffectorTask, CoordinationTask, ClosedFormCoordinationTask, RollTask}
)
"""Shipped task classes (exactly these) whose objectives never read δ̂."""


def delta_free(planner: HierarchicalPlanner) -> bool:
    """Whether δ̂ enters ``planner``'s steps through the actuator rows only.

    True when its limits are the shipped ones in one compiled call (a
    :class:`~uvms_opt.planning.limits.fused.FusedLimits`, whose actuator limit
    has no holding task) and every task is one of the shipped δ̂-free classes
    (exactly: end-effector, coordination, roll, and regularization without
    effort rows). Anything else — a user's task or limit, the effort, gradient
    or holding tasks — may read δ̂ anywhere, and is planned step by step.
    """
    fused = planner._fused
    if not isinstance(fused, FusedLimits) or fused.limits is not planner.limits:
        return False
    for tasks in planner.levels:
        for task in tasks:
            kind = type(task)
            if kind is RegularizationTask and isinstance(task, RegularizationTask):
                if task.effort_weight > 0.0:
                    return False
            elif kind not in _DELTA_FREE_TASKS:
                return False
    return True


@njit(cache=True)
def _within(G: np.ndarray, h: np.ndarray, x: np.ndarray) -> bool:
    """``G x ≤ h`` on every row (exactly: no tolerance)."""
    for i in range(G.shape[0]):
        s = 0.0
        for j in range(G.shape[1]):
            s += G[i, j] * x[j]
        if not s <= h[i]:
            return False
    return True


class _Entry:
    """One state's δ̂-free solve: its result, and what the actuator rows need."""

    __slots__ = ("bias", "mass", "result", "variables")

    def __init__(self, result: HQPResult, mass: np.ndarray, bias: np.ndarray,
                 variables: np.ndarray) -> None:  # fmt: skip
        self.result = result
        self.mass = mass
        self.bias = bias
        self.variables = variables


class FreeSolutions:
    """δ̂-free step solutions kept per state, shared by the runs of a process.

    Parameters
    ----------
    size
        How many states to keep (past it the oldest kept goes first); a 30 s
        run at 20 ms visits 1501.
    """

    def __init__(self, size: int = 20_000) -> None:
        self.size = int(size)
        self._kept: dict[bytes, _Entry] = {}  # insertion order: the oldest goes first
        self._lock = threading.Lock()  # runs in threads (a dask worker's) share it
        self.hits = 0
        self.misses = 0

    def clear(self) -> None:
        """Forget every state."""
        with self._lock:
            self._kept.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._kept)

    def step(
        self,
        planner: HierarchicalPlanner,
        key: bytes,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray,
        delta_hat: np.ndarray,
    ) -> HQPResult | None:
        """ζ_f's result if it satisfies this δ̂'s actuator rows; None: solve the whole stack.

        ``key`` names the planner's inputs (model, settings, period); the
        state's bytes are appended here. ``planner`` must be :func:`delta_free`
        and ``delta_hat`` finite (the caller's checks).
        """
        fused = planner._fused
        if planner.observer is not None or fused is None or fused.limits is not planner.limits:
            return None  # every QP to be seen, or the limits replaced: step by step
        k = b"".join((key, np.float64(t).tobytes(), conf.xi.tobytes(), zeta_prev.tobytes()))
        entry = self._kept.get(k)
        if entry is None:
            return self._solve(planner, fused, k, conf, t, zeta_prev, delta_hat)
        self.hits += 1
        result = entry.result
        if result.status != "optimal":
            return None
        a = fused._actuator
        if a is None:  # no actuator rows: δ̂ enters nowhere
            return result
        _, _, _, G, h, _, widened = _forces_and_rows(
            entry.variables, entry.mass, entry.bias, zeta_prev, delta_hat,
            a.scaling.B_scaled, planner.dt, a.f_lower, a.f_upper, a.headroom,
        )  # fmt: skip
        if widened or not _within(G, h, result.zeta.take(entry.variables)):
            return None
        return result

    def _solve(
        self,
        planner: HierarchicalPlanner,
        fused: FusedLimits,
        k: bytes,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray,
        delta_hat: np.ndarray,
    ) -> HQPResult | None:
        """A state not kept: its stack with this δ̂, solved without the actuator rows, kept.

        The stack's rows are this δ̂'s, so the check needs no second evaluation;
        without them the stack is the same numbers for every δ̂ (nothing else
        in a δ̂-free stack reads it), so ζ_f is too.
        """
        from .solve import solve_stack
        from .stack import build_task_stack

        step = planner.step_context(conf, t, zeta_prev, delta_hat)
        stack = build_task_stack(step, planner._stack, fused, planner._box_labels)
        n_v = stack.lb.shape[0]
        free = stack._replace(G=np.zeros((0, n_v)), h=np.zeros(0), row_labels=(), widened=())
        result = solve_stack(free, planner.solver, free.anchor, planner.observer)
        result.zeta.setflags(write=False)  # shared by the runs that reuse it
        if fused._actuator is None:
            entry = _Entry(result, np.zeros((0, 0)), np.zeros(0), stack.coordinates)
        else:  # what the rows need, computed for the stack already
            entry = _Entry(result, step.mass_matrix, step.bias_forces, stack.coordinates)
        with self._lock:
            self._kept[k] = entry
            while len(self._kept) > self.size:
                del self._kept[next(iter(self._kept))]
            self.misses += 1
        if result.status != "optimal" or stack.widened:
            return None
        x = result.zeta.take(stack.coordinates)
        return result if _within(stack.G, stack.h, x) else None
