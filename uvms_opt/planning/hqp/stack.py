r"""The problems of one HQP step: the stack of levels and hard constraints, and its QPs.

:func:`build_task_stack` asks every task of every level for its objective and
every limit for its inequalities (one :class:`~uvms_opt.planning.tasks.StepContext`
shared by all) and stacks them into a :class:`TaskStack` over the planner's
variables. :func:`build_level`, :func:`build_weighted` and
:func:`build_relaxation` turn a stack into ``qpsolvers.Problem`` objects, so
tests and benchmarks solve exactly what the planner builds (docs/model.md §8).
The checks of the levels and limits, and the diagnosis of a task's or a limit's
bad answer, are in :mod:`.checks` (re-exported here).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import qpsolvers

from ...exceptions import DimensionError, ParameterError
from ..closed_form import RCOND
from ..limits.fused import FusedLimits
from ..limits.limit import Limit
from ..tasks.coordination import ClosedFormCoordinationTask, CoordinationTask
from ..tasks.end_effector import EndEffectorTask
from ..tasks.regularization import RegularizationTask
from ..tasks.roll import RollTask
from ..tasks.step import StepContext
from ..tasks.task import QPTask, apply_weight
from .checks import (
    _level,
    _placed,
    _position,
    _where_task,
    check_levels,
    check_limits,
    constraint_error,
    objective_error,
)
from .kernels import level_qp, select_box, tighten, tighten_select

__all__ = [
    "Level",
    "LevelProblem",
    "TaskStack",
    "build_level",
    "build_relaxation",
    "build_task_stack",
    "build_weighted",
    "check_levels",
    "check_limits",
    "constraint_error",
    "constraint_rows",
    "level_weights",
    "objective_error",
]


_SHIPPED_TASKS = frozenset({EndEffectorTask, CoordinationTask, ClosedFormCoordinationTask,
                            RegularizationTask, RollTask})  # fmt: skip
"""Exactly these classes (not subclasses) return objectives of the contract's shapes
whatever their parameters (their tests check it): their per-step checks are skipped."""


class Level(NamedTuple):
    """One least-squares level ``½‖A ζ − b‖²`` (already weighted)."""

    name: str
    A: np.ndarray  # (k, n)
    b: np.ndarray  # (k,)


class TaskStack(NamedTuple):
    """The levels and hard constraints of one planning step, over n variables.

    Attributes
    ----------
    levels
        Highest priority first.
    lb, ub
        Box bounds of the variables (n,) (the limits' boxes intersected).
    G, h
        The limits' rows ``G ζ ≤ h`` (m, n), (m,) (m may be 0; the actuator rows
        normalized by the bounds).
    coordinates
        Which coordinates of ζ (6+n_joints) the variables are, (n,).
    size
        6 + n_joints.
    box_labels, row_labels
        Names of the variables (n,) and of the rows of G (m,), for reports.
    anchor
        Where a level holds the directions it leaves free (n,): the velocity
        the step starts from (zero if None); it only matters where an
        inequality is active before the levels below fix those directions.
    widened
        Rows already beyond their bound at the start of the step, widened to
        it by their limit (reported with the result like a relaxation).
    """

    levels: tuple[Level, ...]
    lb: np.ndarray
    ub: np.ndarray
    G: np.ndarray
    h: np.ndarray
    coordinates: np.ndarray
    size: int
    box_labels: tuple[str, ...] = ()
    row_labels: tuple[str, ...] = ()
    anchor: np.ndarray | None = None
    widened: tuple[str, ...] = ()

    @property
    def identity(self) -> np.ndarray:
        """I (n, n), the top level's basis."""
        return _identity(self.n)

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.coordinates.shape[0])

    def expand(self, x: np.ndarray) -> np.ndarray:
        """ζ (size,) from the variables x (n,), zero elsewhere."""
        zeta = np.zeros(self.size)
        zeta[self.coordinates] = x
        return zeta


@lru_cache(maxsize=8)
def _identity(n: int) -> np.ndarray:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


class LevelProblem(qpsolvers.Problem):
    """The QP of one strict level in the reduced variable z: ``ζ = origin + basis z``.

    A :class:`qpsolvers.Problem` (solve it with any backend) that also carries
    the map back to ζ and the basis left to the next level.

    Attributes
    ----------
    origin
        ζ*_{k−1}, the optimum of the levels above (n,).
    basis
        Z_{k−1} (n, d), orthonormal columns.
    next_basis
        Z_k (n, d − rank): the directions this level leaves free.
    rank
        Number of directions this level fixes.
    unconstrained
        The unconstrained minimizer ``−P^{-1}q`` if it satisfies every row
        (then it is the optimum), else None.
    """

    def __init__(
        self,
        P: np.ndarray,
        q: np.ndarray,
        G: np.ndarray | None,
        h: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        origin: np.ndarray,
        basis: np.ndarray,
        next_basis: np.ndarray,
        rank: int,
        unconstrained: np.ndarray | None = None,
    ) -> None:
        # qpsolvers.Problem's fields, set as its __init__ would: its checks only reshape a 1-D
        # matrix or a (1, k) vector, which level_qp never returns (a step's hot path).
        self.P, self.q, self.G, self.h = P, q, G, h
        self.A = self.b = None
        self.lb, self.ub = lb, ub
        self.origin = origin
        self.basis = basis
        self.next_basis = next_basis
        self.rank = rank
        self.unconstrained = unconstrained

    def zeta(self, z: np.ndarray) -> np.ndarray:
        """The variables ``origin + basis z`` (n,)."""
        return self.origin + self.basis @ z


def build_level(
    stack: TaskStack,
    k: int,
    origin: np.ndarray | None = None,
    basis: np.ndarray | None = None,
    rcond: float = RCOND,
    reg: float = 1e-6,
    anchor: np.ndarray | None = None,
) -> LevelProblem:
    """The QP of strict level ``k`` on the optimal set ``origin + span(basis)`` of those above.

    Parameters
    ----------
    stack
        The step's levels and hard constraints.
    k
        Level index (0 = top).
    origin, basis
        ζ*_{k−1} (n,) and Z_{k−1} (n, d); None for the top level (0 and I).
    rcond, reg
        Rank cut and definiteness (:class:`~.settings.SolverSettings`).
    anchor
        Where the level holds the directions it leaves free (n,); default
        ``stack.anchor`` (then zero).

    Returns
    -------
    LevelProblem
        ``min ½ zᵀPz + qᵀz`` s.t. the hard constraints on ``origin + basis z``
        (box bounds when the basis is the identity).
    """
    level = stack.levels[k]
    n = stack.n
    top = basis is None
    if top and origin is not None:
        raise ParameterError("origin", "the top level (basis None) starts from ζ = 0")
    o = np.zeros(n) if origin is None else origin
    z = stack.identity if basis is None else basis
    if anchor is None:
        anchor = stack.anchor if stack.anchor is not None else np.zeros(n)
    # Below the top level the optimum above lies on its active rows up to rounding
    # (h_z ≈ −1e-16 there): _FEAS_TOL keeps z = 0 feasible for backends that check strictly.
    P, q, nxt, rank, gz, hz, x, feasible = level_qp(
        level.A, level.b, o, z, anchor, top, rcond, reg, stack.lb, stack.ub, stack.G, stack.h
    )
    shortcut = x if feasible else None
    if top:
        has_rows = stack.G.shape[0] > 0
        return LevelProblem(P, q, stack.G if has_rows else None, stack.h if has_rows else None,
                            stack.lb, stack.ub, o, z, nxt, rank, shortcut)  # fmt: skip
    if hz.shape[0] == 0:
        return LevelProblem(P, q, None, None, None, None, o, z, nxt, rank, shortcut)
    return LevelProblem(P, q, gz, hz, None, None, o, z, nxt, rank, shortcut)


def level_weights(n_levels: int, base: float) -> np.ndarray:
    """Weighted mode: ``base**(L − 1 − k)`` for k = 0 (top) … L − 1."""
    return base ** np.arange(n_levels - 1, -1, -1, dtype=float)


def build_weighted(stack: TaskStack, weight_base: float = 10.0) -> qpsolvers.Problem:
    """The weighted-mode QP: ``min Σ_k w_k ½‖A_k ζ − b_k‖²`` s.t. the hard constraints."""
    P, q = weighted_objective(stack, weight_base)
    has_g = stack.G.shape[0] > 0
    return qpsolvers.Problem(
        P, q, stack.G if has_g else None, stack.h if has_g else None, None, None, stack.lb, stack.ub
    )


def weighted_objective(
    stack: TaskStack, weight_base: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    """P (n, n), q (n,) of :func:`build_weighted`: ``Σ_k w_k A_kᵀA_k``, ``−Σ_k w_k A_kᵀb_k``."""
    w = _weights(len(stack.levels), float(weight_base))
    P = np.zeros((stack.n, stack.n))
    q = np.zeros(stack.n)
    for wk, level in zip(w, stack.levels, strict=True):
        a_t = level.A.T
        if wk == 1.0:  # the lowest level: 1 · x is x, one product less
            P += a_t @ level.A
            q -= a_t @ level.b
        else:
            P += wk * (a_t @ level.A)
            q -= wk * (a_t @ level.b)
    return 0.5 * (P + P.T), q


@lru_cache(maxsize=16)
def _weights(n_levels: int, base: float) -> tuple[float, ...]:
    """:func:`level_weights` as floats, once per stack size."""
    return tuple(float(w) for w in level_weights(n_levels, base))


def constraint_rows(stack: TaskStack) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Every hard constraint as ``C ζ ≤ d`` (finite rows only) with its label."""
    n = stack.n
    names = stack.box_labels or tuple(f"x{i}" for i in range(n))
    rows, rhs, labels = [], [], []
    for i in range(n):
        if np.isfinite(stack.ub[i]):
            rows.append(np.eye(n)[i])
            rhs.append(stack.ub[i])
            labels.append(f"{names[i]} upper")
        if np.isfinite(stack.lb[i]):
            rows.append(-np.eye(n)[i])
            rhs.append(-stack.lb[i])
            labels.append(f"{names[i]} lower")
    row_names = stack.row_labels or tuple(f"g{i}" for i in range(stack.G.shape[0]))
    for i in range(stack.G.shape[0]):
        rows.append(stack.G[i])
        rhs.append(stack.h[i])
        labels.append(row_names[i])
    return np.array(rows).reshape(-1, n), np.array(rhs), labels


def build_relaxation(stack: TaskStack, eps: float = 1e-8) -> qpsolvers.Problem:
    r"""The smallest relaxation of the hard constraints, a QP in ``[ζ; s]``.

    .. math::

        \min_{ζ, s} \tfrac12 \lVert s \rVert^2 + \tfrac{ε}{2} \lVert ζ \rVert^2
        \quad \text{s.t.} \quad C ζ − s ≤ d, \; s ≥ 0,

    with every hard constraint a row of ``C ζ ≤ d`` (box rows in m/s or rad/s,
    actuator rows as fractions of the bounds).
    """
    C, d, _ = constraint_rows(stack)
    n, m = stack.n, C.shape[0]
    P = np.diag(np.concatenate([np.full(n, eps), np.ones(m)]))
    G = np.hstack([C, -np.eye(m)])
    lb = np.concatenate([np.full(n, -np.inf), np.zeros(m)])
    return qpsolvers.Problem(P, np.zeros(n + m), G, d, None, None, lb, None)


def build_task_stack(
    step: StepContext,
    levels: Sequence[tuple[str, Sequence[QPTask]]],
    limits: Sequence[Limit] | FusedLimits,
    box_labels: tuple[str, ...] = (),
) -> TaskStack:
    """The :class:`TaskStack` of one step: every level's objectives, every limit's rows.

    Parameters
    ----------
    step
        The step's context (its ``variables`` are the stack's).
    levels
        ``(name, tasks)`` per level, highest priority first; the tasks of a
        level stack their rows, each weighted by its ``weight``
        (:func:`~uvms_opt.planning.tasks.task.apply_weight`).
    limits
        The hard constraints: box bounds are intersected (the tightest
        wins), rows concatenated in order; or the shipped ones as
        :class:`~uvms_opt.planning.limits.fused.FusedLimits` (one call, the
        same numbers).
    box_labels
        Names of the variables (n,) for reports.

    Raises
    ------
    ParameterError, DimensionError
        A task's objective or a limit's constraint is not what its contract
        says; the message names it (``levels[i][j] (Class)``, ``limits[i]
        (Class)``) and the field.
    """
    idx = step.variables
    size = step.size
    n = idx.shape[0]
    if isinstance(limits, FusedLimits):  # the shipped limits in one call, the same numbers
        lb_v, ub_v, G, h, labels, widened = limits.evaluate(step)
    else:
        lb_v, ub_v, G, h, labels, widened = _constraints(step, limits, idx, n, size)
    built = []
    for name, tasks in levels:
        if len(tasks) == 1:  # _on_variables inlined: the shipped stacks' hot path
            task = tasks[0]
            try:
                obj = task.compute_qp_objective(step)
            except ParameterError as e:
                raise _placed(e, _level(levels, tasks), 0, task) from None
            if type(task) in _SHIPPED_TASKS:  # objectives of the contract's shapes (tested)
                A, b, on_variables = obj
            else:
                try:
                    A, b, on_variables = obj.A, obj.b, obj.on_variables
                    cols = n if on_variables else size
                    if A.ndim != 2 or b.ndim != 1 or A.shape != (b.shape[0], cols):
                        raise objective_error(_level(levels, tasks), 0, task, obj, step, n, size)
                except (AttributeError, TypeError, IndexError):
                    raise objective_error(_level(levels, tasks), 0, task, obj, step, n,
                                          size) from None  # fmt: skip
            w = task.weight
            if w is not None:
                A, b = _weigh(w, A, b, _level(levels, tasks), 0, task)
            if not on_variables:
                A = _columns(A, idx)
        else:
            parts = [_on_variables(_level(levels, tasks), j, task, step, idx, n, size)
                     for j, task in enumerate(tasks)]
            A = np.concatenate([a for a, _ in parts])
            b = np.concatenate([b for _, b in parts])
        built.append(Level(name, A, b))
    return TaskStack(
        levels=tuple(built), lb=lb_v, ub=ub_v, G=G, h=h, coordinates=idx, size=size,
        box_labels=box_labels, row_labels=labels, anchor=step.zeta_prev.take(idx),
        widened=widened,
    )  # fmt: skip


def _constraints(
    step: StepContext, limits: Sequence[Limit], idx: np.ndarray, n: int, size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
    """Every limit's constraint, checked: the box on the variables, the rows, labels, widened."""
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    g_parts: list[np.ndarray] = []
    h_parts: list[np.ndarray] = []
    labels: tuple[str, ...] = ()
    widened: tuple[str, ...] = ()
    for limit in limits:  # positions only on the error path (_position)
        c = limit.compute_qp_inequalities(step)
        try:
            c_lb, c_ub, G, h = c.lb, c.ub, c.G, c.h
            if c_lb is not None or c_ub is not None:
                if c_lb is None:
                    c_lb = np.full(size, -np.inf)
                if c_ub is None:
                    c_ub = np.full(size, np.inf)
                if c_lb.shape != (size,) or c_ub.shape != (size,):
                    raise constraint_error(_position(limits, limit), limit, c, n, size)
                boxes.append((c_lb, c_ub))
            if G is not None:
                if h is None:
                    raise constraint_error(_position(limits, limit), limit, c, n, size)
                on_variables = c.on_variables
                rows = h.shape[0]
                if G.ndim != 2 or G.shape[0] != rows or G.shape[1] != (n if on_variables else size):
                    raise constraint_error(_position(limits, limit), limit, c, n, size)
                g_parts.append(G if on_variables else np.ascontiguousarray(G[:, idx]))
                h_parts.append(h)
                names = c.labels or tuple(f"{limit.name} {r}" for r in range(rows))
                if len(names) != rows:
                    raise constraint_error(_position(limits, limit), limit, c, n, size)
                labels = names if not labels else labels + names
            elif h is not None:
                raise constraint_error(_position(limits, limit), limit, c, n, size)
            if c.widened:
                widened = widened + c.widened
        except (AttributeError, TypeError, IndexError):
            raise constraint_error(_position(limits, limit), limit, c, n, size) from None
    if not boxes:
        lb_v, ub_v = np.full(n, -np.inf), np.full(n, np.inf)
    elif len(boxes) == 1:
        lb_v, ub_v = select_box(boxes[0][0], boxes[0][1], idx)
    else:
        lb, ub = boxes[0]
        for other_lb, other_ub in boxes[1:-1]:
            lb, ub = tighten(lb, ub, other_lb, other_ub)
        lb_v, ub_v = tighten_select(lb, ub, boxes[-1][0], boxes[-1][1], idx)
    if not g_parts:
        G, h = np.zeros((0, n)), np.zeros(0)
    elif len(g_parts) == 1:
        G, h = g_parts[0], h_parts[0]
    else:
        G, h = np.concatenate(g_parts), np.concatenate(h_parts)
    return lb_v, ub_v, G, h, labels, widened


def _on_variables(
    k: int, j: int, task: QPTask, step: StepContext, idx: np.ndarray, n: int, size: int
) -> tuple[np.ndarray, np.ndarray]:
    """Task j of level k: its objective, checked, weighted, with A on the variables (n columns)."""
    try:
        obj = task.compute_qp_objective(step)
    except ParameterError as e:
        raise _placed(e, k, j, task) from None
    try:
        A, b, on_variables = obj.A, obj.b, obj.on_variables
        if A.ndim != 2 or b.ndim != 1 or A.shape != (b.shape[0], n if on_variables else size):
            raise objective_error(k, j, task, obj, step, n, size)
    except (AttributeError, TypeError, IndexError):
        raise objective_error(k, j, task, obj, step, n, size) from None
    w = task.weight
    if w is not None:
        A, b = _weigh(w, A, b, k, j, task)
    return (A, b) if on_variables else (_columns(A, idx), b)


def _columns(A: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``A[:, idx]``, the same F-ordered copy, at half the cost of the fancy index."""
    return A.T.take(idx, 0).T


def _weigh(
    w: np.ndarray | float, A: np.ndarray, b: np.ndarray, k: int, j: int, task: QPTask
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~uvms_opt.planning.tasks.task.apply_weight`, its error naming the task's place."""
    try:
        return apply_weight(w, A, b, "weight")
    except DimensionError as e:
        raise DimensionError(f"{_where_task(k, j, task)}.weight", e.expected, e.actual) from None
