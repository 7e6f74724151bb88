"""The loop's parts by name: planners (reference sources), estimators and allocators.

Three registries (:class:`~uvms_opt.registry.Registry`) beside the controllers'
(:data:`uvms_opt.control.CONTROLLERS`); :func:`uvms_opt.sim.build_method`
assembles a run from them, and ``uvms-opt simulate --help`` lists them. A
planner entry builds a *reference source* (:class:`ReferenceSource`): the
closed form planned offline before the run (:class:`OfflinePlan`), or the
hierarchical QP planned in the loop (:class:`OnlineHQP`).
"""

from __future__ import annotations

import copy
import hashlib
import pickle
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..allocation.base import Allocator
from ..allocation.pseudo_inverse import PseudoInverseAllocator
from ..allocation.qp import QPAllocator
from ..control.base import Reference
from ..estimation.base import Estimator
from ..exceptions import ParameterError
from ..model.uvms import UVMSModel
from ..planning.config import PlannerConfig
from ..planning.hqp import HierarchicalPlanner, build_hqp_planner
from ..planning.hqp.reuse import FreeSolutions
from ..planning.planner import KinematicPlanner, Plan, build_planner, integrate_configuration
from ..planning.trajectories import Trajectory
from ..registry import Registry
from .scenario import Scenario

__all__ = [
    "ALLOCATORS",
    "DISTURBANCE",
    "ESTIMATORS",
    "PLANNERS",
    "AllocatorFactory",
    "EstimatorFactory",
    "OfflinePlan",
    "OnlineHQP",
    "PlannedState",
    "PlannerFactory",
    "ReferenceSamples",
    "ReferenceSource",
    "build_allocator",
    "build_estimator",
    "build_reference",
    "cached_plan",
    "recorded_table",
]

DISTURBANCE = "disturbance estimate"
"""What a controller ``needs`` and an estimator ``provides`` when the law reads the
estimator's lumped-disturbance state (``StateEstimate.disturbance``)."""


# ----------------------------------------------------------------------------- references
class PlannedState(NamedTuple):
    """The planned motion at one sample: ξ_d, ζ_d, ζ̇_d (6+n,) and the planner's status."""

    xi: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    status: str


@runtime_checkable
class ReferenceSource(Protocol):
    """Where the loop takes ξ_d, ζ_d, ζ̇_d from, one sample at a time.

    Attributes
    ----------
    time
        The sample times t_k = k Δt of the run (N,) [s].
    trajectory
        The end-effector reference the plan follows.
    planner
        The planner behind it.
    """

    @property
    def time(self) -> np.ndarray:  # noqa: D102
        ...

    @property
    def trajectory(self) -> Trajectory:  # noqa: D102
        ...

    @property
    def planner(self) -> KinematicPlanner:  # noqa: D102
        ...

    def reference(self, k: int, t: float, delta_hat: np.ndarray) -> PlannedState:
        """The planned state at sample k, t = t_k [s], called once per period in order.

        ``delta_hat`` (6+n,) [N, N·m] is the controller's latest disturbance
        estimate (of the period before; zero at k = 0).
        """
        ...

    def offline_plan(self) -> Plan:
        """The whole plan on the planned state with no disturbance estimate (δ̂ = 0)."""
        ...


class OfflinePlan:
    """A planner run before the loop on its own planned state (the closed form of (6)-(8)).

    Parameters
    ----------
    planner
        The planner (:func:`~uvms_opt.planning.build_planner`, or any
        :class:`~uvms_opt.planning.KinematicPlanner`).
    xi0
        ξ_d(0) (6+n,) [m, rad].
    duration
        Horizon [s]; None: the trajectory's.
    plan
        ``planner.run(xi0, duration)`` when it is known already (the registry's
        closed-form planners keep their recent plans, :func:`cached_plan`).
    """

    def __init__(
        self,
        planner: KinematicPlanner,
        xi0: np.ndarray,
        duration: float | None = None,
        plan: Plan | None = None,
    ) -> None:
        self.planner = planner
        self.plan = planner.run(xi0, duration) if plan is None else plan
        self.time = self.plan.time
        self.trajectory = planner.trajectory

    def reference(self, k: int, t: float, delta_hat: np.ndarray) -> PlannedState:
        """Sample k of the plan (``t`` and ``delta_hat`` are not used)."""
        p = self.plan
        return PlannedState(p.xi[k], p.zeta[k], p.zeta_dot[k], p.status)

    def offline_plan(self) -> Plan:
        """The plan."""
        return self.plan


class OnlineHQP:
    """The hierarchical QP planned in the loop (docs/model.md §13).

    Each period it plans from its *own* planned state ξ_d — integrated from
    the velocity it planned the period before, like the closed form's, never
    from the estimate — and from that velocity ζ_prev, with the controller's
    latest disturbance estimate δ̂ in the actuator-feasibility constraint;
    ζ̇_d is the backward difference of ζ_d (zero at k = 0).

    Parameters
    ----------
    planner
        The hierarchical planner (:func:`~uvms_opt.planning.build_hqp_planner`).
    xi0
        ξ_d(0) (6+n,) [m, rad].
    duration
        Horizon [s]; None: the trajectory's.
    """

    def __init__(
        self, planner: HierarchicalPlanner, xi0: np.ndarray, duration: float | None = None
    ) -> None:
        self.planner = planner
        self.trajectory = planner.trajectory
        self.dt = planner.dt
        horizon = self.trajectory.duration if duration is None else duration
        self.duration = duration
        self.time = np.arange(round(horizon / self.dt) + 1) * self.dt
        self.xi0 = np.array(xi0, dtype=float)
        self.xi = self.xi0.copy()
        self.zeta = np.zeros_like(self.xi)

    def reference(self, k: int, t: float, delta_hat: np.ndarray) -> PlannedState:
        """Plan the period [t_k, t_k+1] from the planned state with δ̂ = ``delta_hat``."""
        if k > 0:
            self.xi = integrate_configuration(self.xi, self.zeta, self.dt)
        zeta, result = self.planner.step(self.xi, t, self.zeta, delta_hat)
        zeta_dot = (zeta - self.zeta) / self.dt if k > 0 else np.zeros_like(zeta)
        self.zeta = zeta
        return PlannedState(self.xi, zeta, zeta_dot, result.status)

    def offline_plan(self) -> Plan:
        """The planner run offline from ξ_d(0) (δ̂ = 0, ζ_prev its own last velocity)."""
        return self.planner.run(self.xi0, self.duration)


@dataclass(frozen=True, eq=False)
class ReferenceSamples:
    """The end-effector reference at the run's samples, evaluated once before the loop.

    Attributes
    ----------
    position
        p_Ed (N, 3) [m], NED.
    rotation
        R_Ed (N, 3, 3), end-effector to NED.
    velocity, acceleration
        ẋ_Ed = [ṗ_Ed; ω_Ed] and ẍ_Ed (N, 6) [m/s, rad/s; m/s², rad/s²].
    """

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def of(cls, source: ReferenceSource) -> ReferenceSamples:
        """The samples of ``source.trajectory`` at ``source.time``."""
        traj = source.trajectory.evaluate_many(source.time)
        return cls(
            np.asarray(traj.position), np.ascontiguousarray(traj.rotation),
            np.asarray(traj.velocity), np.asarray(traj.acceleration),
        )  # fmt: skip

    def reference(self, k: int, planned: PlannedState) -> Reference:
        """The controller's :class:`~uvms_opt.control.Reference` at sample k."""
        return Reference(
            planned.xi, planned.zeta, planned.zeta_dot, self.position[k], self.rotation[k],
            self.velocity[k], self.acceleration[k],
        )  # fmt: skip


# ----------------------------------------------------------------------------- registries
PlannerFactory = Callable[[UVMSModel, Scenario, np.ndarray], ReferenceSource]
"""``factory(model, scenario, xi0)``: the reference source of a run on the nominal
``model``, starting at ξ_d(0) = ``xi0``, over ``scenario.duration``."""

EstimatorFactory = Callable[
    [UVMSModel, Scenario, str, tuple[str, ...], np.ndarray], Estimator | None
]
"""``factory(model, scenario, controller, needs, z0)``: the estimator for the controller
named ``controller`` that needs ``needs``, started from the first measurement ``z0``;
None hands the controller the true state (a simulation-only choice)."""

AllocatorFactory = Callable[[UVMSModel, Scenario], Allocator]
"""``factory(model, scenario)``: the allocator on the nominal ``model``'s actuation."""

PLANNERS: Registry[PlannerFactory] = Registry("planner")
"""The planners by name (reference sources)."""
ESTIMATORS: Registry[EstimatorFactory] = Registry("estimator")
"""The estimators by name; ``provides`` says whether one can carry a disturbance state."""
ALLOCATORS: Registry[AllocatorFactory] = Registry("allocator")
"""The allocators by name."""


_PLANS: OrderedDict[bytes, Plan] = OrderedDict()
_PLANS_LOCK = threading.Lock()
PLAN_CACHE_SIZE = 16
"""How many offline plans :func:`cached_plan` keeps (the most recently used)."""


FREE_SOLUTIONS = FreeSolutions()
"""The online HQP's δ̂-free step solutions, kept for this process's runs
(:mod:`~uvms_opt.planning.hqp.reuse`)."""


def _digest(inputs: object) -> bytes | None:
    """SHA-256 of ``inputs`` pickled; None when they cannot be pickled (then nothing is kept)."""
    try:
        blob = pickle.dumps(inputs, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError, ValueError):
        return None
    return hashlib.sha256(blob).digest()


def cached_plan(model: UVMSModel, config: PlannerConfig, xi0: np.ndarray,
                duration: float | None, plan: Plan | None = None,
                extra: object = None) -> Plan | None:  # fmt: skip
    """The offline plan of these inputs, planned before in this process; or None.

    Called with ``plan``, keeps it (a copy) under these inputs. The key is a
    digest of everything the plan depends on — the nominal model's parameters
    and options, the planner's settings with their trajectory, ξ_d(0), the
    horizon and ``extra`` (a planner's own inputs beyond these: the trajopt
    planner's settings and declared payload) — so that the runs of a campaign,
    whose draws change the plant and the sensors but not these, plan once.
    Only deterministic planners are cached (the closed forms, trajopt: no
    wall-time limit, single-threaded solvers). Inputs that cannot be pickled
    are never cached. A hit is a copy of the plan it keeps: the same numbers
    as planning again.
    """
    key = _digest((model.params, model.options, config, np.asarray(xi0, dtype=float), duration,
                   extra))  # fmt: skip
    if key is None:
        return None
    with _PLANS_LOCK:  # runs in threads (a dask worker's) share the plans
        if plan is not None:
            _PLANS[key] = copy.deepcopy(plan)
            while len(_PLANS) > PLAN_CACHE_SIZE:
                _PLANS.popitem(last=False)
            return plan
        kept = _PLANS.get(key)
        if kept is None:
            return None
        _PLANS.move_to_end(key)
    return copy.deepcopy(kept)


def kept_offline_plan(planner: KinematicPlanner, model: UVMSModel, config: PlannerConfig,
                      xi0: np.ndarray, duration: float | None,
                      extra: object = None) -> OfflinePlan:  # fmt: skip
    """:class:`OfflinePlan` of ``planner``, its plan from :func:`cached_plan` or kept there."""
    plan = cached_plan(model, config, xi0, duration, extra=extra)
    source = OfflinePlan(planner, xi0, duration, plan=plan)
    if plan is None:
        cached_plan(model, config, xi0, duration, source.plan, extra=extra)
    return source


def _closed_form(variant: str) -> PlannerFactory:
    def factory(model: UVMSModel, scenario: Scenario, xi0: np.ndarray) -> ReferenceSource:
        config = replace(scenario.planner, variant=variant)
        planner = build_planner(model, config, xi0)
        return kept_offline_plan(planner, model, config, xi0, scenario.duration)

    return factory


PLANNERS.register(
    "c1", _closed_form("c1"),
    summary="Closed form (7): the proposed planner, self-motion damping; planned offline.",
)  # fmt: skip
PLANNERS.register(
    "c2", _closed_form("c2"),
    summary="Closed form (41): the comparative planner (coordination task); planned offline.",
)  # fmt: skip
PLANNERS.register(
    "pinv", _closed_form("pinv"),
    summary="Closed form: the end-effector task alone by the pseudo-inverse; planned offline.",
)  # fmt: skip


PLANNER_VARIANTS = {"c1": "c1", "c2": "c2", "pinv": "pinv", "hqp": "c1"}
"""The closed-form variant each named planner runs, whatever ``planner.variant`` says."""


def recorded_table(table: Mapping[str, Any], planner: str) -> dict[str, Any]:
    """The scenario ``table`` as run by the planner named ``planner``, for a run's record.

    The planner's name chooses the variant (``c2`` runs (41) even on a
    scenario whose ``planner.variant`` is ``"c1"``, as the shipped ones are);
    the record carries the variant that ran, so that it does not contradict
    its ``components``. The run's numbers are those of the name either way.
    """
    out = dict(table)
    variant = PLANNER_VARIANTS.get(planner)
    plan = out.get("planner")
    if (
        variant is not None
        and isinstance(plan, Mapping)
        and plan.get("variant", variant) != variant
    ):
        out["planner"] = {**plan, "variant": variant}
    return out


@PLANNERS.register("hqp")
def _online_hqp(model: UVMSModel, scenario: Scenario, xi0: np.ndarray) -> ReferenceSource:
    """Hierarchical QP over c1's tasks ([planner.hqp]); a step per period, from its own plan."""
    config = replace(scenario.planner, variant="c1")
    planner = build_hqp_planner(model, config, scenario.hqp, xi0=xi0)
    key = _digest((model.params, model.options, config, scenario.hqp,
                   np.asarray(xi0, dtype=float), planner.dt))  # fmt: skip
    if key is not None:
        planner.reuse_free_solutions(FREE_SOLUTIONS, key)
    return OnlineHQP(planner, xi0, scenario.duration)


@PLANNERS.register("trajopt")
def _trajopt(model: UVMSModel, scenario: Scenario, xi0: np.ndarray) -> ReferenceSource:
    """Whole-path trajectory optimization ([planner.trajopt], declared payload); offline."""
    from ..planning.trajopt import TrajoptSettings, build_trajopt_planner

    settings = TrajoptSettings.from_table(scenario.table.get("planner", {}).get("trajopt"))
    payload = (scenario.plant.payload_mass, scenario.plant.payload_net_weight)
    planner = build_trajopt_planner(model, scenario.planner, settings, payload, xi0)
    return kept_offline_plan(planner, model, scenario.planner, xi0, scenario.duration,
                             extra=("trajopt", settings, payload))  # fmt: skip


@PLANNERS.register("rhc")
def _rhc(model: UVMSModel, scenario: Scenario, xi0: np.ndarray) -> ReferenceSource:
    """Receding-horizon trajopt ([planner.rhc], [planner.trajopt]; δ̂ for the payload); online."""
    from ..planning.trajopt import RecedingSettings, TrajoptSettings, build_receding_horizon

    tables = scenario.table.get("planner", {})
    trajopt = TrajoptSettings.from_table(tables.get("trajopt"))
    settings = RecedingSettings.from_table(tables.get("rhc"))
    return build_receding_horizon(model, scenario.planner, trajopt, settings, xi0,
                                  scenario.duration)  # fmt: skip


@ESTIMATORS.register("ekf", provides=(DISTURBANCE,))
def _ekf(
    model: UVMSModel, scenario: Scenario, controller: str, needs: tuple[str, ...],
    z0: np.ndarray,
) -> Estimator | None:  # fmt: skip
    """EKF of [estimator]; with a disturbance state if the controller needs one or augment."""
    cfg = scenario.estimator_for(controller)
    # R from the sensor noise the scenario declares, floored so that it stays definite.
    r = np.maximum(scenario.sensors.noise.sigma, cfg.sigma_floor) ** 2
    augment = DISTURBANCE in needs or cfg.augment
    return cfg.build(model, scenario.dt, r, augment, z0)


@ESTIMATORS.register("exact")
def _exact(
    model: UVMSModel, scenario: Scenario, controller: str, needs: tuple[str, ...],
    z0: np.ndarray,
) -> Estimator | None:  # fmt: skip
    """None: the controller sees the true state (simulation only)."""
    return None


@ALLOCATORS.register("pinv")
def _pinv(model: UVMSModel, scenario: Scenario) -> Allocator:
    """Pseudo-inverse (32), clipped to the bounds; blind to actuator faults."""
    return PseudoInverseAllocator(model.thrusters)


@ALLOCATORS.register("qp")
def _qp(model: UVMSModel, scenario: Scenario) -> Allocator:
    """QP allocation within the bounds (default settings); knows the scenario's fault."""
    fault = scenario.plant.fault
    return QPAllocator(model.thrusters, fault=None if fault is None else [fault])


# ----------------------------------------------------------------------------- by name
def build_reference(
    name: str, model: UVMSModel, scenario: Scenario, xi0: np.ndarray
) -> ReferenceSource:
    """The reference source of the planner ``name`` (:data:`PLANNERS`)."""
    return PLANNERS[name].factory(model, scenario, xi0)


def build_estimator(
    name: str,
    model: UVMSModel,
    scenario: Scenario,
    controller: str,
    needs: tuple[str, ...],
    z0: np.ndarray,
) -> Estimator | None:
    """The estimator ``name`` (:data:`ESTIMATORS`) for a controller that needs ``needs``.

    Raises :class:`~uvms_opt.exceptions.ParameterError` (field ``estimator``)
    when the estimator does not provide what the controller needs.
    """
    entry = ESTIMATORS[name]
    missing = [n for n in needs if n not in entry.provides]
    if missing:
        able = [e.name for e in ESTIMATORS.values() if all(n in e.provides for n in needs)]
        raise ParameterError(
            "estimator",
            f"controller {controller!r} needs a {', '.join(missing)}, which {name!r} does not "
            f"provide; expected one of {able}",
        )
    return entry.factory(model, scenario, controller, needs, z0)


def build_allocator(name: str, model: UVMSModel, scenario: Scenario) -> Allocator:
    """The allocator ``name`` (:data:`ALLOCATORS`)."""
    return ALLOCATORS[name].factory(model, scenario)
