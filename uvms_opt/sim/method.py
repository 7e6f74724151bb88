"""One method assembled from named parts, and the closed loop that runs it.

:func:`build_method` turns a scenario and the chosen components (by name from
the registries, or objects built by hand) into a :class:`Method`: the plant,
the nominal model, the reference source and its samples, the estimator, the
controller, the allocator and the run's random generator. :meth:`Method.run`
is the harness's loop (docs/model.md §11, "One control period and the seed");
:class:`~.observer.Observer` hooks see each period without touching the library.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import interrupts
from ..allocation.base import Allocator
from ..control.base import Controller, Reference
from ..control.config import CONTROLLERS, build_controller
from ..estimation.base import Estimator, StateEstimate
from ..exceptions import ConfigError, ParameterError
from ..model.uvms import UVMSModel
from ..names import check_name
from ..planning.hqp import HierarchicalPlanner
from ..planning.planner import KinematicPlanner
from .components import (
    ALLOCATORS,
    ESTIMATORS,
    PLANNERS,
    OfflinePlan,
    OnlineHQP,
    ReferenceSamples,
    ReferenceSource,
    build_allocator,
    build_estimator,
    build_reference,
    recorded_table,
)
from .observer import Observer, Period, as_observer
from .plant import Plant, actuation_parameters
from .result import SimulationResult, allocate_result
from .scenario import Scenario
from .status import assess_run, check_limits
from .truth import record_truth

__all__ = ["Method", "Progress", "build_method", "method_name", "nominal_model"]

_MAX_SPEED = 50.0  # ||ζ|| [m/s, rad/s] beyond which a run is declared diverged
_MAX_PITCH = np.radians(80.0)

Progress = Callable[[float], None]
"""Called with the completed fraction in [0, 1] about every 10 % of a run."""


def method_name(controller: str, planner: str, allocator: str = "pinv") -> str:
    """``<controller>_<planner>``, with ``_<allocator>`` unless it is the pseudo-inverse."""
    name = f"{controller}_{planner}"
    return name if allocator == "pinv" else f"{name}_{allocator}"


def nominal_model(scenario: Scenario) -> UVMSModel:
    """The controller's model of ``scenario``: its UVMS with the ``[plant]`` actuation.

    What components built by hand for :func:`build_method` are built on (no
    uncertainty, payload or current: those are the plant's).
    """
    return UVMSModel(actuation_parameters(scenario.parameters, scenario.plant))


@dataclass(eq=False)
class Method:
    """A runnable method: every part of one closed-loop run, built and wired.

    Built by :func:`build_method`; :meth:`run` runs it once (its parts keep
    state between periods: build a new one to run again).

    Attributes
    ----------
    name
        ``<controller>_<planner>[_<allocator>]`` (:func:`method_name`).
    scenario
        The scenario.
    components
        The name of each part (``planner``, ``controller``, ``allocator``,
        ``estimator``; a class name for a part built by hand).
    model
        The nominal model the controller, estimator, planner and allocator use.
    plant
        The true plant, at the initial state.
    source
        The reference source (:class:`~.components.OfflinePlan` or
        :class:`~.components.OnlineHQP`).
    samples
        The end-effector reference at the run's samples.
    estimator
        The estimator, or None (the controller sees the true state).
    controller, allocator
        The controller and the allocator.
    rng
        The run's generator, past the draws of the assembly. Without dropout
        the run draws the noise of all its periods from it at its start.
    z0
        The first measurement z_0 (6+n,), drawn at the assembly (the EKF starts there).
    initial_state
        (ξ0, ζ0) (6+n,) of the plant and the plan.
    build_time
        Wall time of the assembly [s] (planning included, warm-up excluded).
    """

    name: str
    scenario: Scenario
    components: dict[str, str]
    model: UVMSModel
    plant: Plant
    source: ReferenceSource
    samples: ReferenceSamples
    estimator: Estimator | None
    controller: Controller
    allocator: Allocator
    rng: np.random.Generator
    z0: np.ndarray
    initial_state: tuple[np.ndarray, np.ndarray]
    build_time: float = 0.0
    _ran: bool = field(default=False, repr=False)

    @property
    def time(self) -> np.ndarray:
        """The sample times t_k of the run (N,) [s]."""
        return self.source.time

    def new_plant(self) -> Plant:
        """Another plant equal to :attr:`plant` at the start.

        The same draws of a fresh generator seeded by the scenario: the plant draws first.
        """
        rng = np.random.default_rng(self.scenario.seed)
        return _plant(self.model, self.scenario, rng, *self.initial_state)

    def run(
        self,
        observers: Iterable[Observer | Callable[[Period], object]]
        | Observer
        | Callable[[Period], object] = (),
        progress: Progress | None = None,
    ) -> SimulationResult:
        """Run the closed loop and record it.

        Parameters
        ----------
        observers
            :class:`Observer` objects or callables of a :class:`Period` (or one).
        progress
            Called with the completed fraction in [0, 1] about every 10 % of the run.

        Returns
        -------
        SimulationResult
            ``status == "diverged"`` (arrays cut there, the message says why)
            when the state became non-finite or ran away; ``"degraded"``
            (the message counts why) when it reached its end with planner
            steps relaxed, infeasible or failed, allocations failed, the
            end-effector error beyond the scenario's ``ee_error_limit``, or
            more saturated periods than its ``max_saturated_fraction``
            (:mod:`~.status`); the counts are in ``health``.

        Raises
        ------
        KeyboardInterrupt
            Between two periods, when SIGINT arrived under
            :func:`uvms_opt.interrupts.install` (the command line).
        """
        if self._ran:
            raise ConfigError("method", "a Method runs once; build_method() a new one")
        if isinstance(observers, Observer) or callable(observers):
            observers = (observers,)
        try:
            given = list(observers)
        except TypeError:
            raise ParameterError(
                "observers", f"expected a sequence of Observers or callables, got {observers!r}"
            ) from None
        watchers = [as_observer(o) for o in given]
        self._ran = True
        wall0 = _time.perf_counter()
        model, plant, source, samples = self.model, self.plant, self.source, self.samples
        est, ctrl, alloc, rng = self.estimator, self.controller, self.allocator, self.rng
        noise, dropout = self.scenario.sensors.noise, self.scenario.sensors.dropout
        position, rotation = samples.position, samples.rotation
        velocity, acceleration = samples.velocity, samples.acceleration

        n = source.time.shape[0]
        m = model.n_dof
        res = allocate_result(self.name, self.scenario.name, n, m, model.thrusters.n_inputs)
        res.config = {
            "scenario": recorded_table(self.scenario.table, self.components["planner"]),
            "components": dict(self.components),
            "seed": self.scenario.seed,
        }
        for w in watchers:
            w.start(self)
        z0 = self.z0
        tau_prev = np.zeros(m)
        delta_prev = np.zeros(m)  # the controller's latest disturbance estimate
        B = model.thrusters.B
        B_pinv = model.thrusters.B_pinv
        report = max(1, n // 10)
        status, message, last = "ok", "", n
        check = interrupts.check
        times = source.time.tolist()
        nothing = np.zeros(m)  # ξ · 0 is NaN exactly when ξ holds a NaN or an inf
        # without dropout every period k >= 1 draws its noise and nothing else: all at once,
        # the same numbers (MeasurementNoise.samples)
        drawn = noise.samples(rng, n - 1) if dropout == 0.0 and n > 1 else None
        z: np.ndarray | None
        for k in range(n):
            check()  # SIGINT under the command line: stop between two periods
            t = times[k]
            xi, zeta = plant.xi, plant.zeta
            # --- record the true state (what derives from it alone: after the loop)
            res.time[k] = t
            res.xi[k], res.zeta[k] = xi, zeta
            res.f_delivered[k] = plant.f_td
            # ndarray.dot: the BLAS call of @, without the ufunc's overhead (a third of it)
            res.tau_delivered[k] = B.dot(plant.f_td)
            speed = math.sqrt(zeta.dot(zeta))
            if (
                not (math.isfinite(xi.dot(nothing)) and math.isfinite(speed))
                or speed > _MAX_SPEED
                or abs(xi[4]) > _MAX_PITCH
            ):
                status = "diverged"
                message = (
                    f"at t = {t:.2f} s: ||zeta|| = {speed:.3g}, pitch = {np.degrees(xi[4]):.1f} deg"
                )
                last = k  # sample k holds only the runaway state
                break
            # --- measure: the dropout draw (k >= 1), then the noise (unless lost)
            if k == 0:
                z = z0
            elif drawn is not None:
                z = xi + drawn[k - 1]
            else:
                z = None if rng.random() < dropout else noise.measure(xi, rng)
            res.measurement[k] = np.nan if z is None else z
            # --- estimate, plan, control, allocate (timed)
            c0 = _time.perf_counter()
            if est is None:
                estimate = StateEstimate(xi.copy(), zeta.copy())
            elif k == 0:
                estimate = est.correct(z)  # X̂_0 = z_0, ζ̂ = 0: nothing to predict yet
            else:
                estimate = est.step(z, tau_prev)
            planned = source.reference(k, t, delta_prev)
            xi_d, zeta_d = planned.xi, planned.zeta
            ref = Reference(
                xi_d, zeta_d, planned.zeta_dot, position[k], rotation[k],
                velocity[k], acceleration[k],
            )  # fmt: skip
            out = ctrl.compute(t, estimate, ref, tau_prev)
            if watchers:
                for w in watchers:
                    w.before_allocation(k, t, out.u_c)
            a = alloc.allocate(out.u_c, t)
            res.compute_time[k] = _time.perf_counter() - c0
            # --- record what was computed
            res.xi_hat[k], res.zeta_hat[k] = estimate.xi, estimate.zeta
            res.xi_d[k], res.zeta_d[k] = xi_d, zeta_d
            res.e[k], res.e_E[k] = out.e, out.e_E
            res.u[k], res.u_c[k], res.delta_hat[k] = out.u, out.u_c, out.delta_hat
            res.f_command[k] = a.f_td
            res.f_demand[k] = B_pinv.dot(out.u_c)
            res.tau_applied[k] = a.tau
            res.saturated[k] = a.saturated
            res.allocation_status[k] = a.status
            res.planner_status[k] = planned.status
            if watchers:
                p = Period(k, t, xi, zeta, z, estimate, ref, planned.status, out, a,
                           tau_prev, delta_prev)  # fmt: skip
                for w in watchers:
                    w.period(p)
            tau_prev = a.tau
            delta_prev = out.delta_hat
            # --- the plant over [t_k, t_k+1]
            plant.step(t, a.f_td)
            if progress is not None and (k + 1) % report == 0:
                progress((k + 1) / n)
        record_truth(res, plant.model, plant.current, model, samples, last)
        if last < n:
            res.truncate(last)
        res.health = assess_run(res, self.scenario.table, model.thrusters.actuated)
        if status == "ok" and res.health.degraded:
            status, message = "degraded", res.health.message
            plan = self.source.plan if isinstance(self.source, OfflinePlan) else None
            if plan is not None and plan.status not in ("ok", "optimal"):
                # every sample carries the offline plan's status: say what the plan said
                message = f"offline plan {plan.status}: {plan.message}; {message}"
            note = getattr(self.source, "status_note", None)  # an online source's own account
            if callable(note) and note():
                message = f"{note()}; {message}"
        res.status, res.message = status, message
        res.wall_time = self.build_time + (_time.perf_counter() - wall0)
        for w in watchers:
            w.finish(res)
        return res


# ----------------------------------------------------------------------------- assembly
_WARMED: set[tuple[str, str, str, str]] = set()
_WARM_PERIODS = 3


def _label(part: object, kind: str, registry: Any) -> str:
    """The name a part is recorded under: its own, or its class's."""
    if isinstance(part, str):
        return registry.check(part)
    return str(getattr(part, "name", None) or type(part).__name__)


def build_method(
    scenario: Scenario,
    planner: str | KinematicPlanner | ReferenceSource = "c1",
    controller: str | Controller = "proposed",
    allocator: str | Allocator = "pinv",
    estimator: str | Estimator = "ekf",
    *,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    warm: bool = True,
) -> Method:
    """Assemble one method on ``scenario`` from named or hand-built parts.

    The assembly, in the order of the run's random draws (docs/model.md §11):
    the generator ``default_rng(scenario.seed)``; the nominal model
    (:func:`nominal_model`); the allocator; the initial state; the plant (the
    random uncertainty's signs); the reference source (the closed form plans
    here) and its samples; the controller; the first measurement z_0; the
    estimator, started at z_0.

    Parameters
    ----------
    scenario
        The validated scenario (:func:`uvms_opt.sim.load`).
    planner
        A name of :data:`~.components.PLANNERS`; a
        :class:`~uvms_opt.planning.HierarchicalPlanner` (planned online) or
        another :class:`~uvms_opt.planning.KinematicPlanner` (planned
        offline), built on :func:`nominal_model`; or a
        :class:`~.components.ReferenceSource`.
    controller
        A name of :data:`~uvms_opt.control.CONTROLLERS` or a
        :class:`~uvms_opt.control.Controller` (built with ``scenario.dt``).
    allocator
        A name of :data:`~.components.ALLOCATORS` or an
        :class:`~uvms_opt.allocation.Allocator`.
    estimator
        A name of :data:`~.components.ESTIMATORS` or an
        :class:`~uvms_opt.estimation.Estimator` (used as given; the loop
        corrects it with z_0 at k = 0).
    initial_state
        (ξ0, ζ0) (6+n,) of the plant and the plan; default the model's
        ``initial_state()`` (the parameter file's).
    warm
        Before the first assembly of these names in this process, run them
        once untimed for a few periods, so that ``build_time`` and the result's
        ``wall_time`` measure the run, not the numba kernels' compilation or
        cache load. Parts built by hand are warmed with the default names.

    Raises
    ------
    ParameterError
        An unknown name (field ``planner``, ``controller``, ``allocator`` or
        ``estimator``, listing the known ones); a method name that is not a
        name (field ``method``, :func:`~uvms_opt.names.check_name`: a part
        built by hand names it); or an estimator that does not provide what
        the controller needs.
    """
    names = {
        "planner": _label(planner, "planner", PLANNERS),
        "controller": _label(controller, "controller", CONTROLLERS),
        "allocator": _label(allocator, "allocator", ALLOCATORS),
        "estimator": _label(estimator, "estimator", ESTIMATORS),
    }
    # a saved run is <scenario>_<method>.json: a part's name must be a name
    name = check_name("method", method_name(names["controller"], names["planner"],
                                            names["allocator"]))  # fmt: skip
    check_limits(scenario.table)  # checked before any work
    if initial_state is not None:
        initial_state = _initial_state(initial_state, scenario)
    if warm:
        _warm_up(scenario, planner, controller, allocator, estimator, initial_state)
    t0 = _time.perf_counter()
    rng = np.random.default_rng(scenario.seed)
    dt = scenario.dt
    model = nominal_model(scenario)
    alloc = allocator if isinstance(allocator, Allocator) else build_allocator(
        allocator, model, scenario
    )  # fmt: skip
    if initial_state is None:
        xi0, zeta0 = model.initial_state()
    else:
        xi0, zeta0 = (x.copy() for x in initial_state)
    plant = _plant(model, scenario, rng, xi0, zeta0)
    source = _source(planner, model, scenario, xi0)
    samples = ReferenceSamples.of(source)
    ctrl = (
        controller if isinstance(controller, Controller)
        else build_controller(controller, model, scenario.controller, dt)
    )  # fmt: skip
    needs = tuple(getattr(ctrl, "needs", ()))
    if isinstance(controller, str):
        needs = tuple(dict.fromkeys((*CONTROLLERS[controller].needs, *needs)))
    z0 = scenario.sensors.noise.measure(plant.xi, rng)
    est = (
        estimator if isinstance(estimator, Estimator)
        else build_estimator(estimator, model, scenario, names["controller"], needs, z0)
    )  # fmt: skip
    return Method(
        name, scenario, names, model, plant, source, samples, est, ctrl, alloc, rng, z0,
        (xi0.copy(), np.array(zeta0, dtype=float)), build_time=_time.perf_counter() - t0,
    )  # fmt: skip


def _initial_state(initial_state: object, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """``initial_state`` as (ξ0, ζ0), each (6+n,) finite, the joints within their limits.

    Raises
    ------
    ParameterError
        Field ``initial_state``: not a pair of 6+n numbers each, a non-finite
        value, or a joint angle outside [lower, upper] of the parameter file.
    """
    joints = scenario.parameters.manipulator.joints
    n_dof = 6 + len(joints)
    expected = f"expected a pair (xi0, zeta0) of {n_dof} finite numbers each"
    if not isinstance(initial_state, (tuple, list, np.ndarray)):
        raise ParameterError("initial_state", f"{expected}, got {initial_state!r}"[:300])
    if len(initial_state) != 2:
        raise ParameterError("initial_state", f"{expected}, got {len(initial_state)} items")
    pair = []
    for label, x in zip(("xi0", "zeta0"), initial_state, strict=True):
        try:
            a = np.array(x, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"initial_state {label}", f"{expected}, got {x!r}"[:300]) from None
        if a.shape != (n_dof,) or not np.isfinite(a).all():
            raise ParameterError(f"initial_state {label}", f"expected {n_dof} finite values")
        pair.append(a)
    q = pair[0][6:]
    for k, j in enumerate(joints):
        if not j.lower <= q[k] <= j.upper:
            raise ParameterError(
                f"initial_state xi0[{6 + k}]",
                f"joint {k + 1} must lie in [{math.degrees(j.lower):g}, "
                f"{math.degrees(j.upper):g}] deg, got {math.degrees(q[k]):g} deg",
            )
    return pair[0], pair[1]


def _plant(
    model: UVMSModel, scenario: Scenario, rng: np.random.Generator, xi0: np.ndarray,
    zeta0: np.ndarray,
) -> Plant:  # fmt: skip
    """The true plant of ``scenario`` on the nominal ``model``'s parameters (draws first)."""
    return Plant.from_config(model.params, scenario.plant, scenario.dt, rng, xi0, zeta0)


def _source(
    planner: str | KinematicPlanner | ReferenceSource,
    model: UVMSModel,
    scenario: Scenario,
    xi0: np.ndarray,
) -> ReferenceSource:
    if isinstance(planner, str):
        return build_reference(planner, model, scenario, xi0)
    if isinstance(planner, HierarchicalPlanner):
        return OnlineHQP(planner, xi0, scenario.duration)
    if isinstance(planner, KinematicPlanner):
        return OfflinePlan(planner, xi0, scenario.duration)
    if isinstance(planner, ReferenceSource):
        return planner
    raise ParameterError(
        "planner",
        f"expected one of {list(PLANNERS)}, a KinematicPlanner or a ReferenceSource, "
        f"got {planner!r}",
    )


def _warm_up(
    scenario: Scenario,
    planner: object,
    controller: object,
    allocator: object,
    estimator: object,
    initial_state: tuple[np.ndarray, np.ndarray] | None,
) -> None:
    """Run these parts' names once for a few periods, untimed (see :func:`build_method`)."""
    key = (
        planner if isinstance(planner, str) else "hqp"
        if isinstance(planner, HierarchicalPlanner) else "c1",
        controller if isinstance(controller, str) else "proposed",
        allocator if isinstance(allocator, str) else "pinv",
        estimator if isinstance(estimator, str) else "ekf",
    )  # fmt: skip
    if key in _WARMED:
        return
    short = replace(scenario, duration=(_WARM_PERIODS - 1) * scenario.dt)
    try:
        build_method(short, *key, initial_state=initial_state, warm=False).run()
    except ParameterError:
        return  # the real assembly reports it
    _WARMED.add(key)
