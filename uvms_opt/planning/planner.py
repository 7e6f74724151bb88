"""The closed-loop inverse-kinematics planner (docs/model.md §8) and its typed result.

The planner runs on the *planned* state, independent of measurements: at each
period Δt it forms the task targets from the forward kinematics of ξ_d, resolves
ζ_d in closed form, and integrates ``ξ̇_d = J_ξ^{-1}(ξ_d) ζ_d`` over the period
(RK4, ζ_d held). The result hands the controller ξ_d, ζ_d and ζ̇_d.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, NamedTuple, TypeVar

import numpy as np
from numba import njit

from ..exceptions import ParameterError
from ..model.coordinates import coordinate_names, velocity_names
from ..model.kinematics import state_transform_inverse
from ..model.uvms import UVMSModel
from .closed_form import ClosedFormResolver, Variant
from .config import PlannerConfig
from .roll import StaticRoll
from .schedules import AlphaSchedule
from .tasks import (
    Configuration,
    CoordinationTask,
    EndEffectorTask,
    SelfMotionTask,
    coordination_matrix,
)
from .trajectories import Trajectory

if TYPE_CHECKING:  # the module imports the planner: imported when used
    from .trajopt.clearance import HullClearance

__all__ = [
    "ClosedLoopPlanner",
    "KinematicPlanner",
    "Plan",
    "PlannerTasks",
    "build_planner",
    "build_tasks",
    "check_hull_clearance",
    "integrate_configuration",
]

COORDINATES = coordinate_names(3)
"""Names of the generalized coordinates ξ of the paper's 3-joint arm, in order
(:func:`~uvms_opt.model.coordinates.coordinate_names` for n joints)."""
VELOCITIES = velocity_names(3)
"""Names of the velocity coordinates ζ of the paper's 3-joint arm, in order
(:func:`~uvms_opt.model.coordinates.velocity_names` for n joints)."""

_MAX_SPEED = 50.0  # ||ζ_d|| beyond which a plan is declared diverged
_MAX_PITCH = np.radians(80.0)  # J_ξ is singular at ±90°


@njit(cache=True)
def integrate_configuration(xi: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
    """ξ after ``dt`` [s] with ζ held: RK4 on ``ξ̇ = J_ξ^{-1}(ξ) ζ``, shape (6+n,)."""
    k1 = state_transform_inverse(xi) @ zeta
    k2 = state_transform_inverse(xi + 0.5 * dt * k1) @ zeta
    k3 = state_transform_inverse(xi + 0.5 * dt * k2) @ zeta
    k4 = state_transform_inverse(xi + dt * k3) @ zeta
    return xi + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned motion at the planning period, N samples.

    Attributes
    ----------
    variant
        The resolver that made it.
    time
        t [s], (N,).
    xi, zeta, zeta_dot
        ξ_d (N, 6+n), ζ_d (N, 6+n) and ζ̇_d (N, 6+n); ζ_d[k] is the velocity held
        over [t_k, t_{k+1}], ζ̇_d its central difference.
    ee_position, ee_reference
        Planned and reference end-effector positions in NED (N, 3) [m].
    error_position, error_orientation
        ||p_E − p_Ed|| [m] and ||2 vec q(R_E R_Edᵀ)|| [rad] (≈ the error angle) of
        the plan, (N,): the norms of the primary task's error.
    alpha
        α(t) (N,) (1 where unused).
    status
        ``"ok"``, ``"degraded"`` (it ran to its end but some steps were not
        clean: an :class:`~.hqp.HQPPlan`'s relaxed, infeasible or failed steps)
        or ``"diverged"`` (cut where it diverged); docs/model.md §11, "The
        status of a run".
    message
        What degraded it (with counts) or why it diverged, or empty.
    clearance
        The hull clearance of each link and of the payload at every sample,
        checked against a margin (:func:`check_hull_clearance`), or None.
    """

    variant: str
    time: np.ndarray
    xi: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    ee_position: np.ndarray
    ee_reference: np.ndarray
    error_position: np.ndarray
    error_orientation: np.ndarray
    alpha: np.ndarray
    status: str = "ok"
    message: str = ""
    clearance: HullClearance | None = None

    @property
    def ok(self) -> bool:
        """True if the plan ran to the end with every step clean (``status == "ok"``)."""
        return self.status == "ok"

    def integrals(self) -> dict[str, float]:
        """∫||ζ_d||² dt and ∫||ζ̇_d||² dt (trapezoid) over the plan."""
        return {
            "int_zeta_sq": float(np.trapezoid(np.sum(self.zeta**2, axis=1), self.time)),
            "int_zeta_dot_sq": float(np.trapezoid(np.sum(self.zeta_dot**2, axis=1), self.time)),
        }

    def summary(self) -> dict[str, Any]:
        """Scalar metrics of the plan (JSON-ready); ``hull_clearance`` if it was checked."""
        out = {
            "variant": self.variant,
            "status": self.status,
            "message": self.message,
            "duration_s": float(self.time[-1]),
            "max_error_position_m": float(self.error_position.max()),
            "max_error_orientation_deg": float(np.degrees(self.error_orientation.max())),
            **self.integrals(),
            "max_abs_attitude_deg": np.degrees(np.abs(self.xi[:, 3:6]).max(axis=0)).tolist(),
            "q_range_deg": [
                np.degrees(self.xi[:, 6:].min(axis=0)).tolist(),
                np.degrees(self.xi[:, 6:].max(axis=0)).tolist(),
            ],
        }
        if self.clearance is not None:
            out["hull_clearance"] = self.clearance.record()
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """The plan as named columns (time, every ξ_d, ζ_d, ζ̇_d coordinate, errors)."""
        cols: dict[str, np.ndarray] = {"t": self.time}
        n_joints = self.xi.shape[1] - 6
        coordinates, velocities = coordinate_names(n_joints), velocity_names(n_joints)
        for prefix, names, arr in (
            ("xi_d", coordinates, self.xi),
            ("zeta_d", velocities, self.zeta),
            ("zeta_dot_d", velocities, self.zeta_dot),
        ):
            for i, name in enumerate(names):
                cols[f"{prefix}.{name}"] = arr[:, i]
        for i, axis in enumerate("xyz"):
            cols[f"p_E.{axis}"] = self.ee_position[:, i]
            cols[f"p_Ed.{axis}"] = self.ee_reference[:, i]
        cols["e_pos"] = self.error_position
        cols["e_ori"] = self.error_orientation
        cols["alpha"] = self.alpha
        return cols


PlanT = TypeVar("PlanT", bound=Plan)


def check_hull_clearance(plan: PlanT, model: UVMSModel, margin: float | None = None) -> PlanT:
    """``plan`` with its hull clearance (:mod:`.trajopt.clearance`) and the status it implies.

    A plan with a body inside the hull, or a link 2 … n or the payload
    closer to it than ``margin`` [m] (default
    :data:`~.trajopt.clearance.DEFAULT_CLEARANCE_MARGIN`), is ``degraded``
    (a diverged plan stays diverged), the message naming each such body, its
    least clearance and when; the samples are unchanged.
    """
    from .trajopt.clearance import DEFAULT_CLEARANCE_MARGIN, hull_clearance

    margin = DEFAULT_CLEARANCE_MARGIN if margin is None else margin
    clearance = hull_clearance(model, plan.xi, margin, plan.time)
    status, message = plan.status, plan.message
    bad = clearance.violations()
    if bad:
        status = "degraded" if status == "ok" else status
        message = "; ".join([*([message] if message else []), "hull clearance: " + ", ".join(bad)])
    return replace(plan, clearance=clearance, status=status, message=message)


class KinematicPlanner(ABC):
    """Closed-loop inverse kinematics on the planned state (docs/model.md §8): the common loop.

    A subclass resolves one step's velocity (:meth:`velocity`): the closed form
    (:class:`ClosedLoopPlanner`) or the hierarchical QP
    (:class:`~uvms_opt.planning.hqp.HierarchicalPlanner`); :meth:`run` is shared.

    Parameters
    ----------
    model
        The nominal UVMS.
    primary
        End-effector task.
    secondary
        Coordination task of (39), or None.
    self_motion
        Self-motion term of (7), or None.
    dt
        Planning period [s].
    roll
        The roll the plan places the vehicle at (:class:`~.roll.StaticRoll`:
        the restoring moment's equilibrium), or None to hold the roll at its
        initial value (docs/model.md §8).

    Attributes
    ----------
    clearance_margin
        The margin [m] :meth:`run` checks the plan's hull clearance against
        (:func:`check_hull_clearance`; None: the default).
    """

    clearance_margin: float | None = None

    def __init__(
        self,
        model: UVMSModel,
        primary: EndEffectorTask,
        secondary: CoordinationTask | None = None,
        self_motion: SelfMotionTask | None = None,
        dt: float = 0.02,
        roll: StaticRoll | None = None,
    ) -> None:
        if not dt > 0.0:
            raise ParameterError("dt", f"must be > 0, got {dt}")
        self.model = model
        self.primary = primary
        self.secondary = secondary
        self.self_motion = self_motion
        self.dt = float(dt)
        self.roll = roll

    @property
    @abstractmethod
    def variant(self) -> str:
        """Name of the resolution, recorded in the :class:`Plan`."""

    @abstractmethod
    def velocity(
        self, conf: Configuration, t: float, zeta_prev: np.ndarray | None = None
    ) -> np.ndarray:
        """ζ_d (6+n,) at the planned configuration and time t [s] for the step [t, t + Δt]."""

    @property
    def trajectory(self) -> Trajectory:
        """The end-effector reference."""
        return self.primary.trajectory

    def run(self, xi0: np.ndarray | None = None, duration: float | None = None) -> Plan:
        """Plan from ξ_d(0) = ``xi0`` (default: the model's initial state) over ``duration``.

        The plan carries its hull clearance, checked against :attr:`clearance_margin`
        (:func:`check_hull_clearance`: a plan within it is ``degraded``).
        """
        xi = (self.model.initial_state()[0] if xi0 is None else np.asarray(xi0, float)).copy()
        T = self.trajectory.duration if duration is None else float(duration)
        steps = round(T / self.dt)
        n = steps + 1
        m = xi.shape[0]
        time = np.arange(n) * self.dt
        xis, zetas = np.zeros((n, m)), np.zeros((n, m))
        p_e, p_ref = np.zeros((n, 3)), np.zeros((n, 3))
        e_pos, e_ori, alpha = np.zeros(n), np.zeros(n), np.ones(n)
        status, message = "ok", ""
        zeta = np.zeros(m)
        last = n
        for k in range(n):
            t = time[k]
            if self.roll is not None:
                xi[3] = self.roll(xi)
            conf = Configuration.of(self.model, xi)
            e_E = self.primary.compute_error(conf, t)
            xis[k] = xi
            p_e[k], p_ref[k] = conf.position, conf.position - e_E[:3]
            e_pos[k] = np.linalg.norm(e_E[:3])
            e_ori[k] = np.linalg.norm(e_E[3:])
            if self.self_motion is not None:
                alpha[k] = self.self_motion.schedule(t)
            zeta = self.velocity(conf, t, zeta)
            zetas[k] = zeta
            speed = float(np.linalg.norm(zeta))
            if not np.isfinite(speed) or speed > _MAX_SPEED or abs(xi[4]) > _MAX_PITCH:
                status = "diverged"
                message = (
                    f"at t = {t:.2f} s: ||zeta_d|| = {speed:.3g}, "
                    f"pitch = {np.degrees(xi[4]):.1f} deg"
                )
                last = k + 1
                break
            if k < n - 1:
                xi = integrate_configuration(xi, zeta, self.dt)
        sl = slice(0, last)
        zeta_dot = (
            np.gradient(zetas[sl], time[sl], axis=0) if last > 1 else np.zeros_like(zetas[sl])
        )
        plan = Plan(
            variant=self.variant,
            time=time[sl], xi=xis[sl], zeta=zetas[sl], zeta_dot=zeta_dot,
            ee_position=p_e[sl], ee_reference=p_ref[sl],
            error_position=e_pos[sl], error_orientation=e_ori[sl], alpha=alpha[sl],
            status=status, message=message,
        )  # fmt: skip
        return check_hull_clearance(plan, self.model, self.clearance_margin)


class ClosedLoopPlanner(KinematicPlanner):
    """Closed-loop inverse kinematics with a closed-form resolver (docs/model.md §8).

    Parameters
    ----------
    model
        The nominal UVMS (kinematics only are used).
    resolver
        The closed form (pinv, c1, c2).
    primary
        End-effector task.
    secondary
        Coordination task of (39) (c1, c2).
    self_motion
        Self-motion term of (7) (c1).
    dt
        Planning period [s].
    roll
        The roll the plan places the vehicle at (:class:`~.roll.StaticRoll`:
        the restoring moment's equilibrium), or None to hold the roll at its
        initial value (docs/model.md §8).
    """

    def __init__(
        self,
        model: UVMSModel,
        resolver: ClosedFormResolver,
        primary: EndEffectorTask,
        secondary: CoordinationTask | None = None,
        self_motion: SelfMotionTask | None = None,
        dt: float = 0.02,
        roll: StaticRoll | None = None,
    ) -> None:
        super().__init__(model, primary, secondary, self_motion, dt, roll)
        self.resolver = resolver

    @property
    def variant(self) -> str:
        """The closed form's :class:`~.closed_form.Variant` name."""
        return self.resolver.variant.value

    def velocity(
        self, conf: Configuration, t: float, zeta_prev: np.ndarray | None = None
    ) -> np.ndarray:
        """ζ_d (6+n,) at the planned configuration and time t [s] for the step [t, t + Δt]."""
        v_e = self.primary.compute_target(conf, t, self.dt)
        jac_s = v_s = damping = None
        if self.secondary is not None:
            jac_s = self.secondary.compute_jacobian(conf)
            v_s = self.secondary.compute_target(conf, t, self.dt)
        if self.self_motion is not None:
            damping = self.self_motion.damping(t)
        return self.resolver.resolve(conf.jacobian, v_e, jac_s, v_s, damping, zeta_prev)


class PlannerTasks(NamedTuple):
    """The tasks of a planner configuration (what the closed form and the HQP both resolve)."""

    primary: EndEffectorTask
    secondary: CoordinationTask | None
    self_motion: SelfMotionTask | None
    roll: StaticRoll | None


def build_tasks(
    model: UVMSModel, config: PlannerConfig, xi0: np.ndarray | None = None
) -> PlannerTasks:
    """The tasks of ``config``, the reference starting at the end-effector pose of ξ0.

    ``config.variant`` picks them: ``pinv`` the end-effector task only, ``c2``
    with the coordination task (39), ``c1`` (and ``c1_explicit``) also with the
    self-motion term of (7).
    """
    xi = model.initial_state()[0] if xi0 is None else np.asarray(xi0, dtype=float)
    pose = model.forward_kinematics(xi)
    trajectory = config.trajectory.build(pose[:3, 3], pose[:3, :3])
    primary = EndEffectorTask(trajectory, config.K_f)
    variant = Variant(config.variant)
    secondary = self_motion = None
    if config.n_dof != model.n_dof:
        raise ParameterError(
            "planner.K_zeta",
            f"has {config.n_dof} entries; the model has {model.n_dof} (6 + its "
            f"{model.n_joints} joints): load the scenario on this model",
        )
    if variant is not Variant.PINV:
        if model.n_joints < 2:
            raise ParameterError(
                "planner.variant",
                f"{variant.value}'s coordination task (39) acts on [phi, theta, psi, q1, q2]; "
                f"the model has {model.n_joints} joint(s): use pinv",
            )
        eta_s0 = np.concatenate([xi[3:6], xi[6:8]])
        secondary = CoordinationTask(
            trajectory, coordination_matrix(*config.alpha), eta_s0, config.K_s
        )
    if variant in (Variant.C1, Variant.C1_EXPLICIT):
        self_motion = SelfMotionTask(config.K_zeta, AlphaSchedule(config.lam, config.t_s))
    roll = StaticRoll(model) if config.roll == "static" else None
    return PlannerTasks(primary, secondary, self_motion, roll)


def build_planner(
    model: UVMSModel, config: PlannerConfig, xi0: np.ndarray | None = None
) -> ClosedLoopPlanner:
    """The planner of ``config`` on ``model``, with the reference starting at the pose of ξ0.

    The matrix of (40) is :meth:`~.config.PlannerConfig.motion_distribution_for`
    the model's size (pinv, which does not use it: the identity if the
    scenario gives none for another arm).
    """
    tasks = build_tasks(model, config, xi0)
    n = model.n_dof
    if config.variant == Variant.PINV and config.motion_distribution is None and n != 9:
        w = np.eye(n)
    else:
        w = config.motion_distribution_for(n)
    resolver = ClosedFormResolver(
        Variant(config.variant), model.thrusters.actuated, w,
        config.w_reading, config.singular_threshold, config.singular_damping,
        config.singular_projector,
    )  # fmt: skip
    return ClosedLoopPlanner(
        model, resolver, tasks.primary, tasks.secondary, tasks.self_motion, config.dt, tasks.roll
    )
