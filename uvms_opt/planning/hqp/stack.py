r"""The problems of one HQP step: the stack of levels and hard constraints, and its QPs.

:func:`build_task_stack` asks every task of every level for its objective and
every limit for its inequalities (one :class:`~uvms_opt.planning.tasks.StepContext`
shared by all) and stacks them into a :class:`TaskStack` over the planner's
variables. :func:`build_level`, :func:`build_weighted` and
:func:`build_relaxation` turn a stack into ``qpsolvers.Problem`` objects, so
tests and benchmarks solve exactly what the planner builds (docs/model.md §8).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple, TypeGuard

import numpy as np
import qpsolvers

from ...exceptions import DimensionError, ParameterError, UvmsError
from ..closed_form import RCOND
from ..limits.limit import Constraint, Limit
from ..tasks.step import StepContext
from ..tasks.task import Objective, QPTask, Task, apply_weight, check_weight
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
        super().__init__(P, q, G, h, None, None, lb, ub)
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
    w = level_weights(len(stack.levels), weight_base)
    P = np.zeros((stack.n, stack.n))
    q = np.zeros(stack.n)
    for wk, level in zip(w, stack.levels, strict=True):
        P += wk * (level.A.T @ level.A)
        q -= wk * (level.A.T @ level.b)
    P = 0.5 * (P + P.T)
    has_g = stack.G.shape[0] > 0
    return qpsolvers.Problem(
        P, q, stack.G if has_g else None, stack.h if has_g else None, None, None, stack.lb, stack.ub
    )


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
    limits: Sequence[Limit],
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
        wins), rows concatenated in order.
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
    built = []
    for name, tasks in levels:
        if len(tasks) == 1:  # _on_variables inlined: the shipped stacks' hot path
            task = tasks[0]
            try:
                obj = task.compute_qp_objective(step)
            except ParameterError as e:
                raise _placed(e, _level(levels, tasks), 0, task) from None
            try:
                A, b, on_variables = obj.A, obj.b, obj.on_variables
                cols = n if on_variables else size
                if A.ndim != 2 or b.ndim != 1 or A.shape != (b.shape[0], cols):
                    raise objective_error(_level(levels, tasks), 0, task, obj, step, n, size)
            except (AttributeError, TypeError, IndexError):
                raise objective_error(_level(levels, tasks), 0, task, obj, step, n, size) from None
            w = task.weight
            if w is not None:
                A, b = _weigh(w, A, b, _level(levels, tasks), 0, task)
            if not on_variables:
                A = A[:, idx]
        else:
            parts = [_on_variables(_level(levels, tasks), j, task, step, idx, n, size)
                     for j, task in enumerate(tasks)]
            A = np.concatenate([a for a, _ in parts])
            b = np.concatenate([b for _, b in parts])
        built.append(Level(name, A, b))
    return TaskStack(
        levels=tuple(built), lb=lb_v, ub=ub_v, G=G, h=h, coordinates=idx, size=size,
        box_labels=box_labels, row_labels=labels, anchor=step.zeta_prev[idx],
        widened=widened,
    )  # fmt: skip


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
    return (A, b) if on_variables else (A[:, idx], b)


def _weigh(
    w: np.ndarray | float, A: np.ndarray, b: np.ndarray, k: int, j: int, task: QPTask
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~uvms_opt.planning.tasks.task.apply_weight`, its error naming the task's place."""
    try:
        return apply_weight(w, A, b, "weight")
    except DimensionError as e:
        raise DimensionError(f"{_where_task(k, j, task)}.weight", e.expected, e.actual) from None


def check_levels(levels: object) -> list[tuple[str, tuple[QPTask, ...]]]:
    """The planner's ``levels`` checked: ``(name, tasks)`` per level, highest first.

    Parameters
    ----------
    levels
        A list of levels, each a non-empty list of :class:`~uvms_opt.planning.tasks.QPTask`.
        A :class:`~uvms_opt.planning.tasks.Task`'s ``gain`` must be a finite
        array (k,) ≥ 0; every ``weight`` None, a finite number > 0 or a vector
        of them (normalized in place to a float or a float array).

    Raises
    ------
    ParameterError
        Naming the level (``levels[i]``) or the task (``levels[i][j] (Class)``).
    """
    if isinstance(levels, (str, bytes, QPTask)) or not isinstance(levels, Sequence):
        raise ParameterError("levels", f"expected a list of levels (lists of QPTask), "
                                       f"got {_what(levels)}")  # fmt: skip
    if not levels:
        raise ParameterError("levels", "expected at least one level")
    stack = []
    for k, level in enumerate(levels):
        if isinstance(level, QPTask):
            raise ParameterError(f"levels[{k}]", f"expected a list of tasks, got a "
                                 f"{type(level).__name__}: write [task]")  # fmt: skip
        if isinstance(level, (str, bytes)) or not isinstance(level, Sequence) or not level:
            raise ParameterError(f"levels[{k}]", f"expected a non-empty list of tasks (QPTask), "
                                 f"got {_what(level)}")  # fmt: skip
        tasks = tuple(level)
        for j, task in enumerate(tasks):
            if not isinstance(task, QPTask):
                raise ParameterError(f"levels[{k}][{j}]", f"expected a task (QPTask), got "
                                     f"{_what(task)}")  # fmt: skip
            _check_task(k, j, task)
        stack.append(("+".join(task.name for task in tasks), tasks))
    return stack


def _check_task(k: int, j: int, task: QPTask) -> None:
    where = _where_task(k, j, task)
    w = task.weight
    checked = check_weight(w, f"{where}.weight")
    if w is not None and type(w) is not type(checked):
        task.weight = checked
    if isinstance(task, Task):
        gain = getattr(task, "gain", None)
        if not (_array(gain, 1) and gain.size > 0 and np.all(np.isfinite(gain))
                and np.all(gain >= 0.0)):  # fmt: skip
            raise ParameterError(f"{where}.gain", f"expected a finite array (k,) of gains >= 0 "
                                 f"[1/s], got {_what(gain)}")  # fmt: skip


def check_limits(limits: object) -> tuple[Limit, ...]:
    """The planner's ``limits`` checked: a list of :class:`~uvms_opt.planning.limits.Limit`.

    Raises
    ------
    ParameterError
        ``limits`` not a list, or ``limits[i]`` not a Limit.
    """
    if isinstance(limits, (str, bytes, Limit)) or not isinstance(limits, Sequence):
        raise ParameterError("limits", f"expected a list of Limit (() for none), "
                                       f"got {_what(limits)}")  # fmt: skip
    for i, limit in enumerate(limits):
        if not isinstance(limit, Limit):
            raise ParameterError(f"limits[{i}]", f"expected a Limit, got {type(limit).__name__}")
    return tuple(limits)


# ---------------------------------------------------------------------- diagnosis
# Only on the error path: what exactly is wrong with a task's or a limit's answer.


def _position(items: Sequence[object], item: object) -> int:
    return next(i for i, x in enumerate(items) if x is item)


def _level(levels: Sequence[tuple[str, Sequence[QPTask]]], tasks: Sequence[QPTask]) -> int:
    return next(k for k, (_, t) in enumerate(levels) if t is tasks)


def _where_task(k: int, j: int, task: object) -> str:
    return f"levels[{k}][{j}] ({type(task).__name__})"


def _where_limit(i: int, limit: object) -> str:
    return f"limits[{i}] ({type(limit).__name__})"


def _placed(e: ParameterError, k: int, j: int, task: QPTask) -> ParameterError:
    """``e`` raised by a task's contract check, with the task's place in the levels."""
    prefix = f"{type(task).__name__}."
    if not e.field.startswith(prefix):
        return e
    return type(e)(f"{_where_task(k, j, task)}.{e.field[len(prefix):]}", e.message)


def _what(value: object) -> str:
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    if value is None:
        return "None"
    name = type(value).__name__
    empty = "an empty " if isinstance(value, (list, tuple)) and not value else ""
    return f"{empty}{name}" if empty else f"{'an' if name[0].lower() in 'aeiou' else 'a'} {name}"


def _array(value: object, ndim: int) -> TypeGuard[np.ndarray]:
    return isinstance(value, np.ndarray) and value.ndim == ndim and value.dtype.kind in "fiu"


def objective_error(
    k: int, j: int, task: QPTask, obj: object, step: StepContext, n: int, size: int
) -> UvmsError:
    """The one-line error for task j of level k whose objective ``obj`` breaks the contract."""
    where = _where_task(k, j, task)
    method = f"{where}.compute_qp_objective"
    if not isinstance(obj, Objective):
        return ParameterError(method, f"expected an Objective(A, b), got {_what(obj)}")
    cols = n if obj.on_variables else size
    over = "the variables" if obj.on_variables else "ζ"
    if isinstance(task, Task) and type(task).compute_qp_objective is Task.compute_qp_objective:
        jac = task.compute_jacobian(step.conf)
        gain = getattr(task, "gain", None)
        rows = gain.shape[0] if _array(gain, 1) else (obj.b.shape[0] if _array(obj.b, 1) else -1)
        if not _array(jac, 2) or jac.shape != (rows, size):
            return ParameterError(f"{where}.compute_jacobian", f"expected an array ({rows}, "
                                  f"{size}), one row per gain, got {_what(jac)}")  # fmt: skip
    A, b = obj.A, obj.b
    if not _array(A, 2):
        return ParameterError(f"{method}().A", f"expected an array (k, {cols}) over {over}, "
                                              f"got {_what(A)}")  # fmt: skip
    if A.shape[1] != cols:
        return DimensionError(f"{method}().A (columns over {over})", (A.shape[0], cols), A.shape)
    if not _array(b, 1):
        return ParameterError(f"{method}().b", f"expected an array ({A.shape[0]},), got {_what(b)}")
    return DimensionError(f"{method}().b (one entry per row of A)", (A.shape[0],), b.shape)


def constraint_error(i: int, limit: Limit, c: object, n: int, size: int) -> UvmsError:
    """The one-line error for limit i whose constraint ``c`` breaks the contract."""
    where = _where_limit(i, limit)
    method = f"{where}.compute_qp_inequalities"
    if not isinstance(c, Constraint):
        return ParameterError(method, f"expected a Constraint, got {_what(c)}")
    for field in ("lb", "ub"):
        v = getattr(c, field)
        if v is not None and not (_array(v, 1) and v.shape == (size,)):
            if _array(v, 1):
                return DimensionError(f"{method}().{field}", (size,), v.shape)
            return ParameterError(f"{method}().{field}",
                                  f"expected None or an array ({size},), got {_what(v)}")
    G, h = c.G, c.h
    cols = n if c.on_variables else size
    over = "the variables" if c.on_variables else "ζ"
    if G is None:
        if h is not None:
            return ParameterError(f"{method}().G", "is None but h is given: give both or neither")
        return ParameterError(method, "the constraint is malformed")
    if not _array(G, 2):
        return ParameterError(f"{method}().G", f"expected an array (r, {cols}) over {over}, "
                                              f"got {_what(G)}")  # fmt: skip
    if G.shape[1] != cols:
        return DimensionError(f"{method}().G (columns over {over})", (G.shape[0], cols), G.shape)
    if h is None:
        return ParameterError(f"{method}().h", f"is None but G has {G.shape[0]} rows: give both")
    if not _array(h, 1):
        return ParameterError(f"{method}().h", f"expected an array ({G.shape[0]},), got {_what(h)}")
    if h.shape[0] != G.shape[0]:
        return DimensionError(f"{method}().h (one entry per row of G)", (G.shape[0],), h.shape)
    labels = c.labels
    if not isinstance(labels, tuple) or not isinstance(c.widened, tuple):
        field = "labels" if not isinstance(labels, tuple) else "widened"
        return ParameterError(f"{method}().{field}",
                              f"expected a tuple of str, got {_what(getattr(c, field))}")
    if labels and len(labels) != G.shape[0]:
        return DimensionError(f"{method}().labels (one per row of G)", (G.shape[0],),
                              (len(labels),))  # fmt: skip
    return ParameterError(method, "the constraint is malformed")
