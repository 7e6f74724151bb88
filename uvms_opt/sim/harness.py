"""The simulation harness: any planner × controller × allocator on the true plant.

One control period k (SPEC §9), at t_k = k Δt:

1. the sensors measure z_k = ξ(t_k) + noise (or nothing: dropout);
2. the estimator predicts over the past period with the force applied then
   and corrects with z_k;
3. the planner gives the reference at t_k (closed form: planned offline
   before the run, on the planned state);
4. the controller computes u_c from the estimate and the reference;
5. the allocator maps u_c to actuator commands within the bounds;
6. the plant integrates [t_k, t_{k+1}] with the command held.

The harness only wires the components and records (:class:`SimulationResult`);
metrics and files read the record. Every random draw comes from one generator
seeded by the scenario.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..allocation.base import Allocator
from ..allocation.faults import Fault
from ..allocation.pseudo_inverse import PseudoInverseAllocator
from ..allocation.qp import QPAllocator
from ..control.base import Reference
from ..control.config import CONTROLLERS, build_controller
from ..estimation.base import Estimator, StateEstimate
from ..estimation.ekf import ExtendedKalmanFilter
from ..exceptions import ParameterError
from ..model.rotations import rotation_log
from ..model.uvms import UVMSModel
from ..planning.config import PlannerConfig
from ..planning.hqp import HQPSettings, build_hqp_planner
from ..planning.planner import build_planner, integrate_configuration
from .plant import Plant, actuation_parameters
from .result import SimulationResult, allocate_result
from .scenario import Scenario

__all__ = ["ALLOCATORS", "ESTIMATORS", "PLANNERS", "method_name", "simulate"]

PLANNERS = ("c1", "c2", "pinv", "hqp")
"""Planner names: the closed-form resolvers of SPEC §6 (planned offline) and the
hierarchical QP of SPEC §11 over c1's tasks (planned online, in the loop)."""
ALLOCATORS = ("pinv", "qp")
"""Allocator names: the pseudo-inverse (32), the QP of SPEC §11 (default settings)."""
ESTIMATORS = ("ekf", "exact")
"""``ekf`` (augmented with the disturbance for ``hinf_ekf``) or ``exact`` (the true state)."""

_MAX_SPEED = 50.0  # ||ζ|| [m/s, rad/s] beyond which a run is declared diverged
_MAX_PITCH = np.radians(80.0)

Progress = Callable[[float], None]


def method_name(controller: str, planner: str, allocator: str = "pinv") -> str:
    """``<controller>_<planner>``, with ``_<allocator>`` unless it is the pseudo-inverse."""
    name = f"{controller}_{planner}"
    return name if allocator == "pinv" else f"{name}_{allocator}"


def _check(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ParameterError(name, f"expected one of {list(choices)}, got {value!r}")


def _allocator(name: str, model: UVMSModel, fault: Fault | None) -> Allocator:
    """The allocator ``name``: the QP knows the actuator fault, the pseudo-inverse does not."""
    _check("allocator", name, ALLOCATORS)
    if name == "qp":
        return QPAllocator(model.thrusters, fault=None if fault is None else [fault])
    return PseudoInverseAllocator(model.thrusters)


def _estimator(
    scenario: Scenario, model: UVMSModel, controller: str, xi0: np.ndarray
) -> ExtendedKalmanFilter:
    cfg = scenario.estimator_for(controller)
    # R from the sensor noise the scenario declares, floored so that it stays definite.
    r = np.maximum(scenario.sensors.noise.sigma, cfg.sigma_floor) ** 2
    augment = controller == "hinf_ekf" or cfg.augment
    return cfg.build(model, scenario.dt, r, augment, xi0)


class _OfflinePlan:
    """The closed form, planned before the run on the planned state (SPEC §6)."""

    def __init__(self, model: UVMSModel, config: PlannerConfig, xi0: np.ndarray,
                 duration: float | None) -> None:  # fmt: skip
        planner = build_planner(model, config, xi0)
        self.plan = planner.run(xi0, duration)
        self.time = self.plan.time
        self.trajectory = planner.trajectory

    def reference(
        self, k: int, t: float, zeta_hat: np.ndarray, delta_hat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        p = self.plan
        return p.xi[k], p.zeta[k], p.zeta_dot[k], p.status


class _OnlineHQP:
    """The hierarchical QP planned in the loop (SPEC §11).

    It integrates its own planned state like the closed form, and plans each
    period with the controller's latest disturbance estimate δ̂ in the actuator
    feasibility constraint, from the velocity it planned for the period before;
    ζ̇_d is the backward difference of ζ_d.
    """

    def __init__(self, model: UVMSModel, config: PlannerConfig, xi0: np.ndarray,
                 duration: float | None, settings: HQPSettings) -> None:  # fmt: skip
        self.planner = build_hqp_planner(model, config, settings, xi0=xi0)
        self.trajectory = self.planner.trajectory
        horizon = self.trajectory.duration if duration is None else duration
        self.time = np.arange(round(horizon / config.dt) + 1) * config.dt
        self.dt = config.dt
        self.xi = np.array(xi0, dtype=float)
        self.zeta = np.zeros_like(self.xi)

    def reference(
        self, k: int, t: float, zeta_hat: np.ndarray, delta_hat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        if k > 0:
            self.xi = integrate_configuration(self.xi, self.zeta, self.dt)
        zeta, result = self.planner.step(self.xi, t, self.zeta, delta_hat)
        zeta_dot = (zeta - self.zeta) / self.dt if k > 0 else np.zeros_like(zeta)
        self.zeta = zeta
        return self.xi, zeta, zeta_dot, result.status


def simulate(
    scenario: Scenario,
    planner: str = "c1",
    controller: str = "proposed",
    allocator: str = "pinv",
    estimator: str = "ekf",
    progress: Progress | None = None,
) -> SimulationResult:
    """Run one method on ``scenario`` and record it.

    Parameters
    ----------
    scenario
        The validated scenario (:func:`uvms_opt.sim.scenario.load`).
    planner, controller, allocator, estimator
        Components by name (:data:`PLANNERS`, :data:`~uvms_opt.control.CONTROLLERS`,
        :data:`ALLOCATORS`, :data:`ESTIMATORS`).
    progress
        Called with the completed fraction in [0, 1] about every 10 % of the run.

    Returns
    -------
    SimulationResult
        ``status == "diverged"`` (arrays cut there, the message says why) when
        the state became non-finite or ran away.
    """
    _check("planner", planner, PLANNERS)
    _check("controller", controller, CONTROLLERS)
    _check("estimator", estimator, ESTIMATORS)
    wall0 = _time.perf_counter()
    rng = np.random.default_rng(scenario.seed)
    dt = scenario.dt
    nominal_params = actuation_parameters(scenario.parameters, scenario.plant)
    model = UVMSModel(nominal_params)
    alloc = _allocator(allocator, model, scenario.plant.fault)
    xi0, zeta0 = model.initial_state()
    plant = Plant.from_config(nominal_params, scenario.plant, dt, rng, xi0, zeta0)

    if planner == "hqp":  # the proposed planner's tasks (c1), recast as a hierarchy
        source: _OfflinePlan | _OnlineHQP = _OnlineHQP(
            model, replace(scenario.planner, variant="c1"), xi0, scenario.duration,
            scenario.hqp,
        )  # fmt: skip
    else:
        source = _OfflinePlan(
            model, replace(scenario.planner, variant=planner), xi0, scenario.duration
        )
    traj = source.trajectory.evaluate_many(source.time)
    ref_rot = np.ascontiguousarray(traj.rotation)
    ctrl = build_controller(controller, model, scenario.controller, dt)
    noise, dropout = scenario.sensors.noise, scenario.sensors.dropout

    n = source.time.shape[0]
    m = model.n_dof
    method = method_name(controller, planner, allocator)
    res = allocate_result(method, scenario.name, n, m, model.thrusters.n_inputs)
    res.config = {
        "scenario": dict(scenario.table),
        "components": {
            "planner": planner, "controller": controller,
            "allocator": allocator, "estimator": estimator,
        },
        "seed": scenario.seed,
    }  # fmt: skip

    z0 = noise.measure(plant.xi, rng)
    est: Estimator | None = None
    if estimator == "ekf":
        est = _estimator(scenario, model, controller, z0)
    tau_prev = np.zeros(m)
    delta_prev = np.zeros(m)  # the controller's latest disturbance estimate
    B = model.thrusters.B
    report = max(1, n // 10)
    status, message, last = "ok", "", n
    for k in range(n):
        t = float(source.time[k])
        xi, zeta = plant.xi, plant.zeta
        # --- record the true state and the disturbance the controller faces
        res.time[k] = t
        res.xi[k], res.zeta[k] = xi, zeta
        res.f_delivered[k] = plant.f_td
        res.tau_delivered[k] = B @ plant.f_td
        zeta_dot = plant.acceleration(t)
        res.delta_true[k] = model.inverse_dynamics(xi, zeta, zeta_dot) - tau_prev
        rot_e, pos_e = plant.model.end_effector_pose(xi)
        res.ee_position[k] = pos_e
        res.ee_reference[k] = traj.position[k]
        res.ee_error_position[k] = math.dist(pos_e, traj.position[k])
        res.ee_error_orientation[k] = math.hypot(*rotation_log(ref_rot[k].T @ rot_e))
        speed = math.sqrt(float(zeta @ zeta))
        if (
            not (np.isfinite(xi).all() and np.isfinite(speed))
            or speed > _MAX_SPEED
            or abs(xi[4]) > _MAX_PITCH
        ):
            status = "diverged"
            message = (
                f"at t = {t:.2f} s: ||zeta|| = {speed:.3g}, pitch = {np.degrees(xi[4]):.1f} deg"
            )
            last = k  # sample k holds only the runaway state
            break
        # --- measure
        lost = k > 0 and dropout > 0.0 and rng.random() < dropout
        z = None if lost else (z0 if k == 0 else noise.measure(xi, rng))
        res.measurement[k] = np.nan if z is None else z
        # --- estimate, plan, control, allocate (timed)
        c0 = _time.perf_counter()
        if est is None:
            estimate = StateEstimate(xi.copy(), zeta.copy())
        elif k == 0:
            estimate = est.correct(z)
        else:
            estimate = est.step(z, tau_prev)
        xi_d, zeta_d, zeta_dot_d, plan_status = source.reference(k, t, estimate.zeta, delta_prev)
        ref = Reference(
            xi_d, zeta_d, zeta_dot_d, traj.position[k], ref_rot[k],
            traj.velocity[k], traj.acceleration[k],
        )  # fmt: skip
        out = ctrl.compute(t, estimate, ref, tau_prev)
        a = alloc.allocate(out.u_c, t)
        res.compute_time[k] = _time.perf_counter() - c0
        # --- record what was computed
        res.xi_hat[k], res.zeta_hat[k] = estimate.xi, estimate.zeta
        res.xi_d[k], res.zeta_d[k] = xi_d, zeta_d
        res.e[k], res.e_E[k] = out.e, out.e_E
        res.u[k], res.u_c[k], res.delta_hat[k] = out.u, out.u_c, out.delta_hat
        res.f_command[k] = a.f_td
        res.f_demand[k] = model.thrusters.B_pinv @ out.u_c
        res.tau_applied[k] = a.tau
        res.saturated[k] = a.saturated
        res.allocation_status[k] = a.status
        res.planner_status[k] = plan_status
        tau_prev = a.tau
        delta_prev = out.delta_hat
        # --- the plant over [t_k, t_k+1]
        plant.step(t, a.f_td)
        if progress is not None and (k + 1) % report == 0:
            progress((k + 1) / n)
    res.status, res.message = status, message
    if last < n:
        res.truncate(last)
    res.wall_time = _time.perf_counter() - wall0
    return res
