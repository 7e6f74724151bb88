"""The hierarchical QP planner: the tasks of (7) and the HQP's own as a lexicographic stack.

The decision variable is the velocity ζ held over the next period Δt. A level
is a list of tasks (:mod:`uvms_opt.planning.tasks`) whose least-squares rows
stack; levels are solved in strict priority (or weighted), every level under
the hard constraints of the limits (:mod:`uvms_opt.planning.limits`).
Modules: :mod:`.settings` (the scenario's ``[planner.hqp]`` table, the solver
settings), :mod:`.checks` (the levels and limits checked, a bad answer
diagnosed), :mod:`.stack` (building the problems), :mod:`.kernels` (numba),
:mod:`.solve` (cascade, weighted, relaxation, results), :mod:`.inputs` (a step's
inputs checked, a refused step), :mod:`.shipped` (the shipped stacks),
:mod:`.plan` (a run's plan and per-step outcomes), :mod:`.planner`.
The math and the measurements are in docs/model.md §8.
"""

from .planner import HierarchicalPlanner, HQPPlan, build_hqp_planner, shipped_stack
from .settings import (
    HQPSettings,
    SolverSettings,
    closed_form_equivalent,
    hqp_metric,
    settings_from_table,
)
from .solve import HQPResult, LevelResult, ProblemObserver, solve_stack
from .stack import (
    Level,
    LevelProblem,
    TaskStack,
    build_level,
    build_relaxation,
    build_task_stack,
    build_weighted,
    level_weights,
)

__all__ = [
    "HQPPlan",
    "HQPResult",
    "HQPSettings",
    "HierarchicalPlanner",
    "Level",
    "LevelProblem",
    "LevelResult",
    "ProblemObserver",
    "SolverSettings",
    "TaskStack",
    "build_hqp_planner",
    "build_level",
    "build_relaxation",
    "build_task_stack",
    "build_weighted",
    "closed_form_equivalent",
    "hqp_metric",
    "level_weights",
    "settings_from_table",
    "shipped_stack",
    "solve_stack",
]
