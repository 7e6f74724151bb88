r"""Solving a built HQP stack: the strict cascade, the weighted QP, the minimal relaxation.

**Cascade (strict mode).** Level k is solved on the optimal set of the levels
above, parametrized as ``ζ = ζ*_{k−1} + Z_{k−1} z`` (null-space form, no
equality rows, each QP smaller than the last); a level whose unconstrained
optimum satisfies every row has it as its optimum, so the backend is only
called where a row binds (``shortcut``). **Weighted mode**: one QP
``Σ_k w_k ½‖A_k ζ − b_k‖²``. Infeasible hard constraints are relaxed by the
smallest slacks first. The derivations are in docs/model.md §8.
Non-finite data never reaches a status ``optimal``: a row that is not a number
is never satisfied (the kernels' checks), a level QP with such data is refused
(``failed: a QP of the step out of range (…)``), task rows that are not
numbers or a ζ that is not finite are ``failed: …`` — each with the fallback;
a step refused for its inputs is ``invalid input: …`` (:mod:`.inputs`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import qpsolvers

from ...exceptions import ParameterError
from ...qp import QPResult, solve
from ...qp.checks import INVALID_INPUT, within_range
from ...qp.daqp_native import solve_daqp
from .kernels import checked_cascade, n_active, unconstrained
from .settings import HQPSettings, SolverSettings
from .stack import (
    LevelProblem,
    TaskStack,
    build_level,
    build_relaxation,
    build_weighted,
    constraint_rows,
    weighted_objective,
)

__all__ = ["HQPResult", "LevelResult", "ProblemObserver", "solve_stack"]

ProblemObserver = Callable[[qpsolvers.Problem, str], None]
"""Called with every QP a solve builds and its origin: ``"hqp level k"``,
``"hqp level k polish"`` (the proximal re-solve), ``"hqp weighted"``,
``"hqp relaxation"``."""

_STATUS_ORDER = ("optimal", "relaxed", "infeasible", "failed", INVALID_INPUT)
_SLACK_TOL = 1e-9  # slacks below this are not a relaxation
# A relaxed row gets s(1 + m) + m, m = 1e-4: a minimal relaxation leaves a set of measure
# zero (one point where rows conflict) that backends report infeasible; this gives it an
# interior of 1e-4 (m/s, rad/s, or a 1e-4 fraction of a bound).
_RELAX_MARGIN = 1e-4
_SHORTCUT = "unconstrained"  # QPResult.backend when the shortcut answered
_EMPTY = np.zeros(0)
_NO_ROWS = np.zeros((0, 0))
_NON_FINITE_ZETA = "failed: the solution is not finite (or beyond ±1e150)"
_REFUSED = "failed: a QP of the step out of range"  # its data not numbers (an overflow)
_DEFAULT_SOLVER = SolverSettings()


def _relaxed(
    stack: TaskStack, settings: SolverSettings, observer: ProblemObserver | None = None
) -> tuple[TaskStack, float, tuple[str, ...]] | None:
    """The stack with its hard constraints minimally relaxed, the largest slack, the relaxed rows.

    The slacks are those of the relaxation QP's ζ, ``s = max(0, C ζ − d)``, so the
    relaxed set contains that ζ whatever the backend's accuracy; should the
    relaxation QP itself fail, ζ = 0 clipped to the box is used (larger slacks,
    still a feasible relaxed set). None when the relaxation QP's data are out
    of range (rows that are not numbers: no relaxed set to speak of).
    """
    n = stack.n
    problem = build_relaxation(stack)
    if observer is not None:
        observer(problem, "hqp relaxation")
    res = _solve(problem, settings)
    if res.status.startswith(_REFUSED):
        return None
    if res.x is not None and np.all(np.isfinite(res.x)):
        x = res.x[:n]
    else:
        x = np.clip(np.zeros(n), np.minimum(stack.lb, stack.ub), stack.ub)
    C, d, labels = constraint_rows(stack)
    s = np.maximum(C @ x - d, 0.0)
    s = np.where(s > _SLACK_TOL, s + _RELAX_MARGIN + _RELAX_MARGIN * s, 0.0)
    lb, ub, h = stack.lb.copy(), stack.ub.copy(), stack.h.copy()
    k = 0
    for i in range(n):
        if np.isfinite(stack.ub[i]):
            ub[i] += s[k]
            k += 1
        if np.isfinite(stack.lb[i]):
            lb[i] -= s[k]
            k += 1
    h += s[k:]
    relaxed = tuple(label for label, si in zip(labels, s, strict=True) if si > 0.0)
    return stack._replace(lb=lb, ub=ub, h=h), float(s.max(initial=0.0)), relaxed


# ----------------------------------------------------------------------------- results
class LevelResult(NamedTuple):
    """The outcome of one level of one step.

    Attributes
    ----------
    name
        The level's name.
    status
        ``"optimal"``, ``"relaxed"`` (solved on relaxed hard constraints),
        ``"infeasible"``, ``"failed: <reason>"`` or ``"invalid input:
        <argument>: …"`` (the step refused before any work, :mod:`.inputs`).
        ``"optimal"`` and ``"relaxed"`` only for a finite ζ.
    residual
        ``‖A ζ − b‖`` at the step's ζ, in the level's weighted units (m/s,
        rad/s for the tasks; fractions of the bounds for the effort); NaN
        for a refused step (not computed).
    rank
        Directions this level fixed (0 when the levels above left none).
    dof
        Free directions it was given.
    solve_time
        Backend time of its QP [s] (0 when no QP was needed).
    """

    name: str
    status: str
    residual: float
    rank: int
    dof: int
    solve_time: float


class _Outcome(NamedTuple):
    """What a solve leaves for the lazily computed parts of :class:`HQPResult`."""

    stack: TaskStack
    x: np.ndarray
    statuses: tuple[str, ...]
    ranks: tuple[int, ...]
    dofs: tuple[int, ...]
    times: tuple[float, ...]


@dataclass(frozen=True, eq=False)
class HQPResult:
    """The outcome of one hierarchical planning step.

    Attributes
    ----------
    zeta
        The planned velocity ζ_d (6+n,) [m/s, rad/s] (zero on fixed coordinates).
    status
        The worst level status (order: optimal, relaxed, infeasible,
        failed, invalid input).
    relaxation
        Largest slack of the hard constraints (0 if none was needed).
    relaxed
        Names of the relaxed constraint rows.
    solve_time
        Sum of the backends' times [s] (0 for a level the shortcut answered).
    wall_time
        Building the levels' QPs and solving them [s].
    levels
        Per level, highest priority first (:class:`LevelResult`, computed on
        first access, as ``n_active``).
    n_active
        Hard-constraint rows active at ζ (within 1e-7 of their bound).
    """

    zeta: np.ndarray
    status: str
    relaxation: float
    relaxed: tuple[str, ...]
    solve_time: float
    wall_time: float
    outcome: _Outcome = field(repr=False)

    @cached_property
    def levels(self) -> tuple[LevelResult, ...]:
        """Status, residual, rank, free directions and backend time of each level."""
        o = self.outcome
        return tuple(
            LevelResult(lv.name, st, _residual(lv.A, lv.b, o.x), r, d, tm)
            for lv, st, r, d, tm in zip(o.stack.levels, o.statuses, o.ranks, o.dofs, o.times,
                                        strict=True)
        )  # fmt: skip

    @cached_property
    def n_active(self) -> int:
        """Hard-constraint rows within 1e-7 of their bound at ζ."""
        st = self.outcome.stack
        return int(n_active(self.outcome.x, st.lb, st.ub, st.G, st.h, 1e-7))

    @property
    def ok(self) -> bool:
        """True if every level is optimal or relaxed."""
        return self.status in ("optimal", "relaxed")

    def residual(self, name: str) -> float:
        """The residual of the level ``name``."""
        for level in self.levels:
            if level.name == name:
                return level.residual
        names = [lv.name for lv in self.levels]
        raise ParameterError("level", f"no level {name!r}; levels: {names}")


def _worst(statuses: Sequence[str]) -> str:
    return max(statuses, key=lambda s: _STATUS_ORDER.index(s.split(":")[0]))


# proxsuite 0.8 reports the degenerate lower levels (rows active above) primal infeasible
# (docs/model.md §8, Backends); solving the closest feasible problem returns the optimum, and
# a point that violates the constraints is still caught by uvms_opt.qp.solve's check.
_BACKEND_OPTIONS: dict[str, dict[str, Any]] = {"proxqp": {"primal_infeasibility_solving": True}}


def _solve(problem: qpsolvers.Problem, settings: SolverSettings) -> QPResult:
    if settings.shortcut:
        # A convex QP whose unconstrained minimizer satisfies every row has it as its optimum.
        if isinstance(problem, LevelProblem):
            if problem.unconstrained is not None:
                return QPResult(problem.unconstrained, "optimal", _SHORTCUT, 0.0)
            return _backend(problem, settings)
        t0 = time.perf_counter()
        G = problem.G if problem.G is not None else _NO_ROWS.reshape(0, problem.q.shape[0])
        x, feasible = unconstrained(
            problem.P, problem.q, G,
            problem.h if problem.h is not None else _EMPTY,
            problem.lb if problem.lb is not None else _EMPTY,
            problem.ub if problem.ub is not None else _EMPTY,
        )  # fmt: skip
        if feasible:
            return QPResult(x, "optimal", _SHORTCUT, time.perf_counter() - t0)
    return _backend(problem, settings)


def _backend(problem: qpsolvers.Problem, settings: SolverSettings) -> QPResult:
    if settings.backend == "daqp" and settings.native:
        res = solve_daqp(problem, settings.tolerance)
    else:
        res = solve(problem, settings.backend, tolerance=settings.tolerance,
                    options=_BACKEND_OPTIONS.get(settings.backend))  # fmt: skip
    if res.status.startswith(INVALID_INPUT):  # the step's inputs were valid: an overflow
        return QPResult(None, f"{_REFUSED} ({res.status})", res.backend, res.solve_time)
    return res


def _touches(problem: qpsolvers.Problem, x: np.ndarray) -> bool:
    """True if ``x`` lies on a constraint of ``problem`` (within 1e-9)."""
    G = problem.G if problem.G is not None else _NO_ROWS
    h = problem.h if problem.h is not None else _EMPTY
    lb = problem.lb if problem.lb is not None else _EMPTY
    ub = problem.ub if problem.ub is not None else _EMPTY
    return bool(n_active(x, lb, ub, G.reshape(-1, x.shape[0]) if G.size == 0 else G, h, 1e-9))


def _residual(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """‖A x − b‖."""
    r = A @ x - b
    return math.sqrt(float(r @ r))


def solve_stack(
    stack: TaskStack,
    settings: SolverSettings | HQPSettings | None = None,
    fallback: np.ndarray | None = None,
    observer: ProblemObserver | None = None,
) -> HQPResult:
    """Solve a :class:`TaskStack` in the settings' mode; failures are reported, not raised.

    Parameters
    ----------
    stack
        The step's levels and hard constraints.
    settings
        Mode, backend, tolerances (default :class:`SolverSettings`; an
        :class:`HQPSettings` stands for its :attr:`~HQPSettings.solver`).
    fallback
        Variables (n,) returned when no level could be solved (default: zero).
    observer
        Called with every QP built (:data:`ProblemObserver`); with an observer
        every strict level is built as a problem (the compiled shortcut pass,
        which builds none, is skipped: the same optimum, tested).
    """
    if settings is None:
        s = _DEFAULT_SOLVER
    elif isinstance(settings, HQPSettings):
        s = settings.solver
    else:
        s = settings
    state = _Relaxation(stack, s, observer)
    L = len(stack.levels)
    # Contradictory bounds: no backend is asked before relaxing (the shortcut cascade of
    # the strict mode checks them itself: _solve_strict).
    if (s.mode == "weighted" or not s.shortcut or observer is not None) and (
        stack.lb > stack.ub
    ).any() and not state.relax():
        return _failed(state, fallback)
    try:
        if s.mode == "weighted":
            return _solve_weighted(state, fallback)
        return _solve_strict(state, fallback)
    except np.linalg.LinAlgError as exc:  # the kernels' SVD on task rows that are not numbers
        status = f"failed: {exc} (task rows)"
        return _report(stack, fallback, [status] * L, [0] * L, [0] * L, [0.0] * L, state,
                       0.0, solved=False)  # fmt: skip


class _Relaxation:
    """The hard constraints in use for a step: as given, or minimally relaxed once."""

    def __init__(
        self, stack: TaskStack, settings: SolverSettings, observer: ProblemObserver | None
    ) -> None:
        self.t0 = time.perf_counter()
        self.observer = observer
        self.stack = stack
        self.settings = settings
        self.work = stack
        self.tried = False
        self.relaxed = False
        self.slack = 0.0
        self.rows: tuple[str, ...] = ()
        self.failure = "infeasible"

    def relax(self) -> bool:
        """Relax once (if allowed); True if ``work`` changed to a relaxed, feasible set."""
        if self.tried:
            return False
        self.tried = True
        if not self.settings.relax:
            return False
        relaxed = _relaxed(self.stack, self.settings, self.observer)
        if relaxed is None:
            return False
        self.work, self.slack, self.rows = relaxed
        self.relaxed = True
        return True

    @property
    def ok_status(self) -> str:
        return "relaxed" if self.relaxed else "optimal"

    def built(self, problem: Any, origin: str) -> Any:
        """``problem``, shown to the observer first."""
        if self.observer is not None:
            self.observer(problem, origin)
        return problem


def _weighted(state: _Relaxation) -> QPResult:
    """The weighted QP of the constraints in use, solved (:func:`_solve`)."""
    s = state.settings
    if not s.shortcut or state.observer is not None:
        return _solve(state.built(build_weighted(state.work, s.weight_base), "hqp weighted"), s)
    # _solve's shortcut on P and q alone: the Problem is only built for the backend.
    work = state.work
    P, q = weighted_objective(work, s.weight_base)
    t0 = time.perf_counter()
    x, feasible = unconstrained(P, q, work.G, work.h, work.lb, work.ub)
    if feasible:
        return QPResult(x, "optimal", _SHORTCUT, time.perf_counter() - t0)
    has_g = work.G.shape[0] > 0
    return _backend(qpsolvers.Problem(P, q, work.G if has_g else None,
                                      work.h if has_g else None, None, None, work.lb,
                                      work.ub), s)  # fmt: skip


def _solve_weighted(state: _Relaxation, fallback: np.ndarray | None) -> HQPResult:
    L = len(state.stack.levels)
    res = _weighted(state)
    solve_time = res.solve_time
    if not res.found and state.relax():
        res = _weighted(state)
        solve_time += res.solve_time
    found = res.found and res.x is not None
    status = state.ok_status if found else res.status
    x = res.x if found else fallback
    return _report(state.work, x, [status] * L, [state.stack.n] + [0] * (L - 1),
                   [state.stack.n] * L, [solve_time] + [0.0] * (L - 1), state, solve_time,
                   solved=found, fallback=fallback)  # fmt: skip


def _solve_strict(state: _Relaxation, fallback: np.ndarray | None) -> HQPResult:
    s = state.settings
    stack = state.stack
    L = len(stack.levels)
    statuses = [state.ok_status] * L
    ranks = [0] * L
    dofs = [0] * L
    times = [0.0] * L
    origin: np.ndarray | None = None
    basis: np.ndarray | None = None
    solved = False
    first = 0
    if s.shortcut and not state.relaxed and state.observer is None:
        # Every level built and answered by its unconstrained optimum, in one kernel,
        # as long as that optimum is feasible; the backend takes over from there.
        levels = stack.levels
        first, o, z, r, d = checked_cascade(
            np.concatenate([lv.A for lv in levels]), np.concatenate([lv.b for lv in levels]),
            np.array([lv.A.shape[0] for lv in levels]), stack.lb, stack.ub, stack.G, stack.h,
            stack.anchor if stack.anchor is not None else np.zeros(stack.n), s.rcond, s.reg,
        )  # fmt: skip
        if first < 0:  # contradictory bounds: relaxed first (solve_stack's check)
            if not state.relax():
                return _failed(state, fallback)
            first = 0
        ranks[:first] = r[:first].tolist()
        dofs[:first] = d[:first].tolist()
        if first == L:
            return _report(stack, o, statuses, ranks, dofs, times, state, 0.0, solved=True,
                           fallback=fallback)  # fmt: skip
        if first > 0:
            origin, basis, solved = o, z, True
    for k in range(first, L):
        dof = stack.n if basis is None else basis.shape[1]
        dofs[k] = dof
        if dof == 0:  # fixed by the levels above: nothing to solve
            statuses[k] = state.ok_status
            continue
        origin_name = f"hqp level {k}"
        problem = state.built(build_level(state.work, k, origin, basis, s.rcond, s.reg),
                              origin_name)  # fmt: skip
        res = _solve(problem, s)
        spent = res.solve_time
        if not res.found and not solved and state.relax():
            problem = state.built(build_level(state.work, k, origin, basis, s.rcond, s.reg),
                                  origin_name)  # fmt: skip
            res = _solve(problem, s)
            spent += res.solve_time
        if (res.found and res.x is not None and res.backend != _SHORTCUT
                and problem.rank < dof and _touches(problem, res.x)):  # fmt: skip
            # An active row couples the level's objective with the directions it leaves
            # free, so μ biases the optimum: one proximal step (anchor there) removes it.
            polished = state.built(build_level(state.work, k, origin, basis, s.rcond, s.reg,
                                               anchor=problem.zeta(res.x)),
                                   f"{origin_name} polish")  # fmt: skip
            again = _solve(polished, s)
            spent += again.solve_time
            if again.found and again.x is not None:
                problem, res = polished, again
        times[k] = spent
        if res.found and res.x is not None:
            origin = problem.zeta(res.x)
            basis = problem.next_basis
            solved = True
            statuses[k] = state.ok_status
            ranks[k] = problem.rank
        else:  # reported; the levels below keep this level's freedom
            statuses[k] = res.status
    return _report(state.work, origin if solved else fallback, statuses, ranks, dofs,
                   times, state, sum(times), solved=solved, fallback=fallback)  # fmt: skip


def _failed(state: _Relaxation, fallback: np.ndarray | None) -> HQPResult:
    """No level solved: contradictory bounds that could not be relaxed."""
    L = len(state.stack.levels)
    return _report(state.stack, fallback, [state.failure] * L, [0] * L, [0] * L, [0.0] * L,
                   state, 0.0, solved=False)  # fmt: skip


def _report(
    stack: TaskStack,
    x: np.ndarray | None,
    statuses: Sequence[str],
    ranks: Sequence[int],
    dofs: Sequence[int],
    times: Sequence[float],
    state: _Relaxation,
    solve_time: float,
    solved: bool,
    fallback: np.ndarray | None = None,
) -> HQPResult:
    if solved and x is not None and not within_range(x):  # NaN, ±inf (or beyond ±1e150)
        statuses, x, solved = [_NON_FINITE_ZETA] * len(statuses), fallback, False
    if x is None:
        x = np.zeros(stack.n)
    if not solved:  # a fallback: finite, and inside the box at least (if it is one)
        if not within_range(x):
            x = np.zeros(stack.n)
        clipped = np.clip(x, np.minimum(stack.lb, stack.ub), stack.ub)
        x = clipped if within_range(clipped) else x
    first = statuses[0]
    uniform = all(st == first for st in statuses)
    return HQPResult(
        zeta=stack.expand(x),
        status=first if uniform else _worst(statuses),
        relaxation=state.slack,
        relaxed=state.rows,
        solve_time=solve_time,
        wall_time=time.perf_counter() - state.t0,
        outcome=_Outcome(stack, x, tuple(statuses), tuple(ranks), tuple(dofs), tuple(times)),
    )
