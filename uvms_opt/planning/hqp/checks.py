r"""The checks of the planner's ``levels`` and ``limits``, and the diagnosis of a bad answer.

:func:`check_levels` and :func:`check_limits` check what a user gives the
planner once, when it is built; :func:`objective_error` and
:func:`constraint_error` say, on the error path only, what exactly is wrong
with a task's :class:`~uvms_opt.planning.tasks.Objective` or a limit's
:class:`~uvms_opt.planning.limits.Constraint` (one line naming its place and field).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeGuard

import numpy as np

from ...exceptions import DimensionError, ParameterError, UvmsError
from ..limits.limit import Constraint, Limit
from ..tasks.step import StepContext
from ..tasks.task import Objective, QPTask, Task, check_weight

__all__ = ["check_levels", "check_limits", "constraint_error", "objective_error"]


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
