"""The simulation harness: any planner × controller × allocator × estimator on the true plant.

:func:`simulate` assembles the method from named or hand-built parts
(:func:`~.method.build_method`) and runs its loop (:meth:`~.method.Method.run`).
One control period k, at t_k = k Δt (docs/model.md §11, "One control period and the seed"):

1. the sensors measure z_k = ξ(t_k) + noise (or nothing: dropout);
2. the estimator predicts over the past period with the force applied then
   and corrects with z_k (at k = 0 it only corrects);
3. the reference source gives ξ_d, ζ_d, ζ̇_d at t_k (the closed form planned
   before the run; the online HQP plans the period from its own planned
   state, with the controller's δ̂ of the period before);
4. the controller computes u_c from the estimate and the reference;
5. the allocator maps u_c to actuator commands within the bounds at t_k;
6. the plant integrates [t_k, t_{k+1}] with the command held.

The loop only wires the components and records (:class:`SimulationResult`;
what derives from the true state alone — the disturbance δ, the end-effector's
pose and errors — is computed for all samples after the loop, :mod:`.truth`);
metrics and files read the record. Every random draw comes from one generator
seeded by the scenario.
"""

from __future__ import annotations

from ..allocation.base import Allocator
from ..control.base import Controller
from ..control.config import CONTROLLERS
from ..estimation.base import Estimator
from ..exceptions import ParameterError
from ..planning.planner import KinematicPlanner
from .components import ALLOCATORS, ESTIMATORS, PLANNERS, ReferenceSource
from .method import Progress, build_method, method_name
from .result import SimulationResult
from .scenario import Scenario

__all__ = ["ALLOCATORS", "CONTROLLERS", "ESTIMATORS", "PLANNERS", "method_name", "simulate"]


def simulate(
    scenario: Scenario,
    planner: str | KinematicPlanner | ReferenceSource = "c1",
    controller: str | Controller = "proposed",
    allocator: str | Allocator = "pinv",
    estimator: str | Estimator = "ekf",
    progress: Progress | None = None,
) -> SimulationResult:
    """Run one method on ``scenario`` and record it.

    Parameters
    ----------
    scenario
        The validated scenario (:func:`uvms_opt.sim.scenario.load`).
    planner, controller, allocator, estimator
        Each a name (:data:`PLANNERS`, :data:`~uvms_opt.control.CONTROLLERS`,
        :data:`ALLOCATORS`, :data:`ESTIMATORS`; an unknown name raises
        :class:`~uvms_opt.exceptions.ParameterError` listing the known ones)
        or a hand-built object: a
        :class:`~uvms_opt.planning.HierarchicalPlanner` (planned each period),
        another :class:`~uvms_opt.planning.KinematicPlanner` (planned before
        the run) or a :class:`~.components.ReferenceSource`; a
        :class:`~uvms_opt.control.Controller`, an
        :class:`~uvms_opt.allocation.Allocator`, an
        :class:`~uvms_opt.estimation.Estimator`, as
        :func:`~.method.build_method` takes them. To start from another
        initial state, or to observe the loop, use
        ``build_method(scenario, …, initial_state=(xi0, zeta0)).run(observers=[…])``.
    progress
        Called with the completed fraction in [0, 1] about every 10 % of the run.

    Returns
    -------
    SimulationResult
        ``status == "diverged"`` (arrays cut there, the message says why) when
        the state became non-finite or ran away; ``"degraded"`` (the message
        and ``health`` count why) when it reached its end with planner steps
        relaxed, infeasible or failed, allocations failed, the end-effector
        error beyond the scenario's ``ee_error_limit``, or more saturated
        periods than its ``max_saturated_fraction``. ``wall_time`` is the assembly
        and the loop, after a warm-up of the same parts in this process
        (:func:`~.method.build_method`, ``warm``): it does not include the
        numba kernels' compilation.
    """
    if not isinstance(scenario, Scenario):  # e.g. simulate("line")
        raise ParameterError(
            "scenario", f"expected a Scenario, got {type(scenario).__name__} {scenario!r:.60}: "
            f"load it first, simulate(load({scenario!r:.60}))",
        )  # fmt: skip
    method = build_method(scenario, planner, controller, allocator, estimator)
    return method.run(progress=progress)
