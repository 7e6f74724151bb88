r"""The hierarchical-QP planner: closed-loop inverse kinematics over levels of task objects.

:class:`HierarchicalPlanner` takes levels (lists of tasks, highest priority
first), limits and solver settings; each step it builds the
:class:`~.stack.TaskStack` from the tasks' objectives and the limits'
inequalities and solves it (:func:`~.solve.solve_stack`).
:func:`build_hqp_planner` builds the shipped stacks from a scenario's
settings (:func:`~.shipped.shipped_stack`). docs/model.md §8.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ...exceptions import DimensionError, ParameterError
from ...model.coordinates import velocity_names
from ...model.uvms import UVMSModel
from ..config import PlannerConfig
from ..limits import Limit
from ..limits.fused import fuse_limits
from ..limits.velocity import default_v_max
from ..planner import KinematicPlanner, Plan, build_tasks
from ..roll import StaticRoll
from ..tasks import (
    ClosedFormCoordinationTask,
    Configuration,
    CoordinationTask,
    EffortGradientTask,
    EndEffectorTask,
    HoldingTask,
    QPTask,
    RegularizationTask,
    SelfMotionTask,
    StepContext,
    actuator_scaling,
)
from .checks import check_levels, check_limits
from .inputs import as_real, refused_step, screen
from .plan import HQPPlan, _Log
from .reuse import FreeSolutions, delta_free
from .settings import HQPSettings, SolverSettings, hqp_metric
from .shipped import shipped_stack
from .solve import HQPResult, ProblemObserver, _worst, solve_stack
from .stack import TaskStack, build_task_stack

__all__ = ["HQPPlan", "HierarchicalPlanner", "build_hqp_planner", "shipped_stack"]

_ROLL_RATE = 3  # p among ζ


def _variables(model: UVMSModel, variables: object) -> np.ndarray:
    size = model.n_dof
    if variables is None:
        return np.flatnonzero(model.thrusters.actuated)
    v = np.asarray(variables)
    if v.dtype == bool:
        if v.shape != (size,):
            raise DimensionError("variables", (size,), v.shape)
        return np.flatnonzero(v)
    if v.ndim != 1 or not np.issubdtype(v.dtype, np.integer) or v.size == 0:
        raise ParameterError("variables", "expected a mask (6+n,) or ascending coordinate indices")
    if np.any(np.diff(v) <= 0) or v[0] < 0 or v[-1] >= size:
        raise ParameterError("variables", f"expected ascending indices in [0, {size - 1}]")
    return v.astype(np.int64)


class HierarchicalPlanner(KinematicPlanner):
    r"""Closed-loop inverse kinematics with the hierarchical QP (docs/model.md §8).

    Offline (:meth:`run`, :meth:`velocity`) it plans on the planned state like
    :class:`~..planner.ClosedLoopPlanner`, with δ̂ = 0 and ζ_prev the previous
    planned velocity; online (:meth:`step`) it plans from the state it is
    given (the harness gives it its own integrated plan) with the
    controller's disturbance estimate.

    Parameters
    ----------
    model
        The nominal UVMS: kinematics, M*, n* (no current, no payload), B^+, bounds.
    levels
        Levels, highest priority first: each a list of tasks
        (:class:`~uvms_opt.planning.tasks.QPTask`) whose rows stack. One of them
        must be an :class:`~uvms_opt.planning.tasks.EndEffectorTask` (the
        reference the plan follows).
    limits
        Hard constraints (:class:`~uvms_opt.planning.limits.Limit`) kept by every level.
        The shipped ones, of exactly their classes, are evaluated together in one
        compiled call with the same numbers (:mod:`~uvms_opt.planning.limits.fused`);
        a subclass or a limit of one's own is asked every step.
    solver
        :class:`~.settings.SolverSettings` (an :class:`~.settings.HQPSettings`
        stands for its solver part and is kept as :attr:`settings`); default
        strict, daqp native, shortcut.
    dt
        Planning period Δt [s].
    roll
        Static-roll placement (:class:`~..roll.StaticRoll`; the roll rate must
        not be a variable) or None.
    variables
        The coordinates of ζ the QP decides: a mask (6+n,) or ascending
        indices; default the actuated ones (roll rate fixed at 0, as the
        closed form). The others are held at zero.
    primary
        The end-effector task the plan's errors are measured by (default:
        the first one in ``levels``).

    Attributes
    ----------
    index
        The variables (n_v,).
    level_names
        One name per level: its task's ``name``, or the names joined by ``+``.
    settings
        The :class:`~.settings.HQPSettings` the stack was built from, or None.
    observer
        Called with every QP a step builds (:data:`~.solve.ProblemObserver`), or None.
    """

    def __init__(
        self,
        model: UVMSModel,
        levels: Sequence[Sequence[QPTask]],
        limits: Sequence[Limit] = (),
        solver: SolverSettings | HQPSettings | None = None,
        dt: float = 0.02,
        roll: StaticRoll | None = None,
        variables: object = None,
        primary: EndEffectorTask | None = None,
    ) -> None:
        stack = check_levels(levels)
        names = tuple(name for name, _ in stack)
        if len(set(names)) != len(names):
            raise ParameterError("levels", f"level names must differ (set task.name): {names}")
        limits = check_limits(limits)
        if solver is not None and not isinstance(solver, (SolverSettings, HQPSettings)):
            raise ParameterError("solver", "expected SolverSettings, HQPSettings or None (e.g. "
                                 f"SolverSettings(backend='daqp')), got {solver!r}")  # fmt: skip
        every = [task for _, tasks in stack for task in tasks]
        if primary is None:
            primary = next((t for t in every if isinstance(t, EndEffectorTask)), None)
        if primary is None:
            raise ParameterError(
                "levels", "needs an EndEffectorTask: the reference the plan follows"
            )
        super().__init__(model, primary, _secondary(every), _self_motion(every), dt, roll)
        if isinstance(solver, HQPSettings):
            self.settings: HQPSettings | None = solver
            self.solver = solver.solver
        else:
            self.settings = None
            self.solver = solver if solver is not None else SolverSettings()
        self.index = _variables(model, variables)
        if roll is not None and _ROLL_RATE in self.index:
            raise ParameterError("variables", "a static-roll plan needs the roll rate p fixed")
        self.levels = tuple(tasks for _, tasks in stack)
        self.limits = tuple(limits)
        self._fused = fuse_limits(self.limits, model.n_dof)  # None: the general path
        self.level_names = names
        self.observer: ProblemObserver | None = None
        self.metric: np.ndarray | None = None  # Q of the shipped stack (build_hqp_planner)
        self._stack = tuple(stack)
        self._scaling = actuator_scaling(model)
        self._size = model.n_dof
        self._zero = np.zeros(model.n_dof)
        self._zero.setflags(write=False)
        labels = velocity_names(model.n_joints)
        self._box_labels = tuple(labels[i] for i in self.index)
        self._log: _Log | None = None
        self._helpers: tuple[EffortGradientTask, HoldingTask] | None = None
        self._reuse: tuple[FreeSolutions, bytes] | None = None

    @property
    def variant(self) -> str:
        """``"hqp-strict"`` or ``"hqp-weighted"``."""
        return f"hqp-{self.solver.mode}"

    # ------------------------------------------------------------------ building
    def step_context(
        self,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> StepContext:
        """The :class:`~uvms_opt.planning.tasks.StepContext` of the step [t, t + Δt] at ``conf``."""
        zp = self._zero if zeta_prev is None else np.asarray(zeta_prev, dtype=float)
        dh = self._zero if delta_hat is None else np.asarray(delta_hat, dtype=float)
        return StepContext(self.model, conf, t, self.dt, zp, dh, self.index, self._scaling)

    def build_stack(
        self,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> TaskStack:
        """The levels and hard constraints of the step [t, t + Δt] at ``conf``.

        Parameters
        ----------
        conf
            The configuration planned from.
        t
            Time [s].
        zeta_prev
            Velocity at the start of the step (6+n,) [m/s, rad/s] (default 0).
        delta_hat
            Disturbance estimate δ̂ (6+n,) [N, N·m] (default 0).
        """
        step = self.step_context(conf, t, zeta_prev, delta_hat)
        fused = self._fused
        if fused is None or fused.limits is not self.limits:  # limits replaced after building
            return build_task_stack(step, self._stack, self.limits, self._box_labels)
        return build_task_stack(step, self._stack, fused, self._box_labels)

    # ------------------------------------------------------------------ solving
    def solve(
        self,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> HQPResult:
        """Plan the step [t, t + Δt] at ``conf``: build the stack, then solve it.

        :meth:`build_stack`, then :func:`~.solve.solve_stack`. When no level can
        be solved ζ_prev (clipped to the bounds) is returned with the failing
        status. Rows a limit widened (``stack.widened``) are reported like a
        relaxation. Inputs that are not numbers are refused first
        (:meth:`step`, "Invalid input").
        """
        invalid = screen(self._size, conf.xi, "conf.xi", t, zeta_prev, delta_hat)
        if invalid is not None:
            return refused_step(self.level_names, self.index, self.model.n_dof, invalid, zeta_prev)
        return self._solve(conf, t, zeta_prev, delta_hat)

    def _solve(self, conf: Configuration, t: float, zeta_prev: np.ndarray | None,
               delta_hat: np.ndarray | None) -> HQPResult:  # fmt: skip
        stack = self.build_stack(conf, t, zeta_prev, delta_hat)
        # the fallback: ζ_prev on the variables (the stack's anchor; zero without ζ_prev)
        result = solve_stack(stack, self.solver, stack.anchor, self.observer)
        if stack.widened:  # reported like a relaxation: the bound was not kept
            result = HQPResult(
                result.zeta, _worst([result.status, "relaxed"]), result.relaxation,
                (*result.relaxed, *stack.widened), result.solve_time, result.wall_time,
                result.outcome,
            )  # fmt: skip
        return result

    def velocity(
        self, conf: Configuration, t: float, zeta_prev: np.ndarray | None = None
    ) -> np.ndarray:
        """ζ_d (6+n,) at the planned configuration and time t [s] (offline: δ̂ = 0)."""
        result = self.solve(conf, t, zeta_prev)
        if self._log is not None:
            self._log.add(result)
        return result.zeta

    def step(
        self,
        xi: np.ndarray,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> tuple[np.ndarray, HQPResult]:
        """Online planning from a given state.

        Parameters
        ----------
        xi
            Generalized position ξ (6+n,) [m, rad] planned from (the harness
            passes the planner's own integrated state).
        t
            Time [s].
        zeta_prev
            Velocity at the start of the period (6+n,) [m/s, rad/s] (the
            previous ζ_d); it enters τ(ζ) and n*.
        delta_hat
            The controller's latest disturbance estimate δ̂ (6+n,) [N, N·m].

        Returns
        -------
        zeta_d
            The planned velocity over [t, t + Δt] (6+n,), always finite.
        result
            The step's :class:`~.solve.HQPResult` (status per level, residuals, times).

        Raises
        ------
        DimensionError
            ``xi``, ``zeta_prev`` or ``delta_hat`` not of shape (6+n,).
        ArgumentTypeError
            ``t`` not a number.

        Notes
        -----
        ξ, ζ_prev, δ̂ not finite (or beyond ±1e150), or t not finite: nothing is
        built, every level is ``"invalid input: <argument>: …"`` and ζ_d is
        ζ_prev if valid, else zero (:mod:`.inputs`). ``"optimal"`` is only
        ever a finite ζ.
        """
        xi = as_real(xi)  # complex, bool, str are left for screen to refuse
        if xi.shape != (self.model.n_dof,):
            raise DimensionError("xi", (self.model.n_dof,), xi.shape)
        invalid = screen(self.model.n_dof, xi, "xi_hat", t, zeta_prev, delta_hat)
        if invalid is not None:
            result = refused_step(self.level_names, self.index, self.model.n_dof, invalid,
                                  zeta_prev)  # fmt: skip
        else:
            conf = Configuration.of(self.model, xi)
            kept = None
            if self._reuse is not None:
                free, key = self._reuse
                zp = self._zero if zeta_prev is None else np.asarray(zeta_prev, dtype=float)
                dh = self._zero if delta_hat is None else np.asarray(delta_hat, dtype=float)
                kept = free.step(self, key, conf, t, zp, dh)
            result = kept if kept is not None else self._solve(conf, t, zeta_prev, delta_hat)
        return result.zeta, result

    def reuse_free_solutions(self, free: FreeSolutions, key: bytes) -> bool:
        """Let :meth:`step` reuse the δ̂-free solutions ``free`` keeps (:mod:`.reuse`).

        ``key`` names everything the steps depend on besides (t, ξ, ζ_prev, δ̂):
        the model, the settings, the trajectory (the caller's digest). Only a
        :func:`~.reuse.delta_free` planner is set up; the return says whether
        this one was. The steps' ζ_d are the same whether a solution is found
        kept or computed.
        """
        if not delta_free(self):
            self._reuse = None
            return False
        self._reuse = (free, bytes(key))
        return True

    def run(self, xi0: np.ndarray | None = None, duration: float | None = None) -> HQPPlan:
        """Plan offline (as :meth:`~..planner.KinematicPlanner.run`), with per-step outcomes.

        ``status`` is ``degraded`` when the plan ran to its end but a step was
        not ``optimal`` (relaxed, widened, infeasible, failed, invalid input).
        """
        T = self.trajectory.duration if duration is None else float(duration)
        log = _Log(round(T / self.dt) + 1, self.level_names)
        self._log = log
        try:
            plan = super().run(xi0, duration)
        finally:
            self._log = None
        n = plan.time.shape[0]
        base = {f.name: getattr(plan, f.name) for f in dataclasses.fields(Plan)}
        hqp = HQPPlan(
            **base,
            statuses=log.statuses[:n], level_names=log.names, residuals=log.residuals[:n],
            relaxation=log.relaxation[:n], solve_time=log.solve_time[:n],
            relaxed_rows=log.relaxed_rows,
        )  # fmt: skip
        counts = hqp.step_counts()
        parts = [f"{counts[f'n_{w}']} of {counts['n_steps']} HQP steps {w}"
                 for w in ("relaxed", "infeasible", "failed") if counts[f"n_{w}"]]  # fmt: skip
        if plan.status != "diverged" and parts:  # a clearance message kept after the counts
            message = "; ".join([*parts, *([plan.message] if plan.message else [])])
            return replace(hqp, status="degraded", message=message)
        return hqp

    # ------------------------------------------------------------------ energy helpers
    def _energy(self) -> tuple[EffortGradientTask, HoldingTask]:
        if self._helpers is None:
            self._helpers = (EffortGradientTask(self.model),
                             HoldingTask(self.model, rcond=self.solver.rcond))  # fmt: skip
        return self._helpers

    def static_effort(self, xi: np.ndarray, delta_hat: np.ndarray | None = None) -> float:
        """c(ξ) (:meth:`~uvms_opt.planning.tasks.EffortGradientTask.static_effort`)."""
        return self._energy()[0].static_effort(xi, delta_hat)

    def payload_force(self, xi: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """f_E (3,) [N] (:meth:`~uvms_opt.planning.tasks.HoldingTask.payload_force`)."""
        return self._energy()[1].payload_force(xi, delta_hat)

    def holding_force(
        self, xi: np.ndarray, f_E: np.ndarray, rest: np.ndarray | None = None
    ) -> np.ndarray:
        """F_h (5+n,) [N, N·m] (:meth:`~uvms_opt.planning.tasks.HoldingTask.holding_force`)."""
        return self._energy()[1].holding_force(xi, f_E, rest)


def _secondary(tasks: Sequence[QPTask]) -> CoordinationTask | None:
    for task in tasks:
        if isinstance(task, CoordinationTask):
            return task
        if isinstance(task, ClosedFormCoordinationTask):
            return task.coordination
    return None


def _self_motion(tasks: Sequence[QPTask]) -> SelfMotionTask | None:
    for task in tasks:
        if isinstance(task, SelfMotionTask):
            return task
        found = getattr(task, "self_motion", None)
        if isinstance(task, (RegularizationTask, ClosedFormCoordinationTask)) and found is not None:
            return found
    return None


def build_hqp_planner(
    model: UVMSModel,
    config: PlannerConfig,
    settings: HQPSettings | None = None,
    xi0: np.ndarray | None = None,
    metric: np.ndarray | None = None,
) -> HierarchicalPlanner:
    """The hierarchical planner over the tasks of ``config`` (as :func:`~..planner.build_planner`).

    ``config.variant`` picks the tasks: ``pinv`` the end-effector task only
    (metric I), ``c2`` with the coordination task, ``c1`` also with the
    self-motion damping; ``settings`` the rest of the stack
    (:func:`shipped_stack`). ``metric`` defaults to :func:`~.settings.hqp_metric`
    of ``config``; the default settings' ``v_max`` is sized for the model.
    """
    s = settings if settings is not None else HQPSettings(v_max=default_v_max(model.n_joints))
    size = model.n_dof
    if s.v_max.shape != (size,):
        raise DimensionError("hqp.v_max", (size,), s.v_max.shape)
    t = build_tasks(model, config, xi0)
    if t.roll is not None and s.roll != "fixed":
        raise ParameterError("hqp.roll", "a static-roll plan needs roll 'fixed'")
    if s.secondary == "closed_form" and t.secondary is None:
        raise ParameterError("hqp.secondary", "'closed_form' needs a coordination task")
    q = hqp_metric(config) if metric is None else np.asarray(metric, dtype=float)
    if q.shape != (size, size):
        raise DimensionError("metric", (size, size), q.shape)
    levels, limits = shipped_stack(model, t.primary, t.secondary, t.self_motion, s, q)
    variables = None if s.roll == "fixed" else np.ones(size, dtype=bool)
    planner = HierarchicalPlanner(model, levels, limits, s, config.dt, t.roll, variables)
    planner.metric = q
    return planner
