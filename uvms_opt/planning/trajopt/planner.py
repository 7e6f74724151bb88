"""The trajectory-optimization planner: the whole path at once, returned as a typed Plan.

:class:`TrajoptPlanner` warm-starts from the proposed closed form c1 (its plan
fitted by the spline in least squares), runs the SQP of :mod:`.sqp` on the
problem of :mod:`.problem`, and samples the optimized spline at the planning
period into a :class:`TrajoptPlan` — the same :class:`~..planner.Plan` the
closed form returns (ξ_d, ζ_d, ζ̇_d at every sample), with the SQP's record.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...model.currents import paper_current
from ...model.uvms import UVMSModel
from ..config import PlannerConfig
from ..planner import KinematicPlanner, Plan, build_planner, build_tasks, check_hull_clearance
from ..tasks import Configuration
from .clearance import hull_clearance
from .kernels import dynamics_arrays, point_currents, point_values
from .problem import TrajoptProblem
from .settings import TrajoptSettings
from .sqp import IterationRecord, SQPResult, solve_sqp

__all__ = ["TrajoptPlan", "TrajoptPlanner", "build_trajopt_planner"]

_HELD = np.array([5, 6])  # ψ and q1 in ξ: held by the "c1_heading_held" warm start


@dataclass(frozen=True, eq=False)
class TrajoptPlan(Plan):
    """A :class:`~..planner.Plan` of the trajectory optimization, with its SQP record.

    ζ_d and ζ̇_d are the spline's: ζ_d = J_ξ ξ̇_d and ζ̇_d = J_ξ ξ̈_d + J̇_ξ ξ̇_d at
    each sample (not a difference of samples).

    Attributes
    ----------
    sqp_status
        The SQP's status (:data:`~.sqp.STATUSES`); the plan is ``ok`` only if ``optimal``.
    iterations
        One :class:`~.sqp.IterationRecord` per SQP iteration.
    predicted_effort
        F = B⁺(M*ζ̇_d + n*) of the plan's model (in the current it declares) at every
        sample (N, 5+n) [N, N·m].
    predicted_energy
        ∫‖F‖² dt over the samples (trapezoid) [N²·s].
    warm_start_energy
        The same of the warm start (its spline fit, at the collocation points,
        Simpson) [N²·s] — beside :attr:`collocation_energy`, the optimum's.
    collocation_energy
        Simpson's Σ w_i ‖F_i‖² at the collocation points of the optimum [N²·s].
    planning_time
        Wall time [s]: warm start, SQP and sampling.
    declared_payload
        (mass [kg], net weight [N]) the plan's dynamics carry.
    hull_clearance, warm_start_clearance
        The least clearance of each link and of the payload from the hull
        over the plan and over the c1 plan it warm-starts from [m] (:mod:`.clearance`; the
        plan's full record in :attr:`~..planner.Plan.clearance`).
    """

    sqp_status: str = ""
    iterations: tuple[IterationRecord, ...] = ()
    predicted_effort: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    predicted_energy: float = float("nan")
    warm_start_energy: float = float("nan")
    collocation_energy: float = float("nan")
    planning_time: float = float("nan")
    declared_payload: tuple[float, float] = (0.0, 0.0)
    hull_clearance: dict[str, float] = field(default_factory=dict)
    warm_start_clearance: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The closed form's summary and the SQP's outcome (JSON-ready)."""
        out = super().summary()
        out["trajopt"] = {
            "sqp_status": self.sqp_status,
            "n_iterations": len(self.iterations),
            "predicted_energy": self.predicted_energy,
            "collocation_energy": self.collocation_energy,
            "warm_start_energy": self.warm_start_energy,
            "planning_time_s": self.planning_time,
            "declared_payload": list(self.declared_payload),
            "hull_clearance_m": self.hull_clearance,
            "warm_start_hull_clearance_m": self.warm_start_clearance,
            "iterations": [r.as_dict() for r in self.iterations],
        }
        return out


class TrajoptPlanner(KinematicPlanner):
    """Whole-path trajectory optimization (docs/trajopt.md) behind the planner interface.

    Parameters
    ----------
    model
        The nominal UVMS (the kinematics; its dynamics without payload).
    config
        The scenario's planner settings (the tasks: c1's, which also warm-start).
    settings
        The trajectory optimization's settings.
    payload
        The declared payload (mass [kg], net weight [N]) the plan's dynamics carry.
    xi0
        ξ_d(0) the reference starts at (default: the model's initial state).
    """

    def __init__(
        self,
        model: UVMSModel,
        config: PlannerConfig,
        settings: TrajoptSettings,
        payload: tuple[float, float] = (0.0, 0.0),
        xi0: np.ndarray | None = None,
    ) -> None:
        config = replace(config, variant="c1")
        tasks = build_tasks(model, config, xi0)
        super().__init__(model, tasks.primary, tasks.secondary, None, config.dt, None)
        self.config = config
        self.settings = settings
        self.payload = (float(payload[0]), float(payload[1]))
        mass, weight = self.payload
        self.plan_model = (
            UVMSModel(model.params.with_payload(mass, weight), model.options)
            if mass > 0.0 or weight != 0.0 else model
        )  # fmt: skip
        self.current = paper_current() if settings.declared_current == "paper" else None
        self._warm = build_planner(model, config, xi0)
        self.last_result: SQPResult | None = None
        self._plan: TrajoptPlan | None = None

    @property
    def variant(self) -> str:
        """``"trajopt"``."""
        return "trajopt"

    def velocity(
        self, conf: Configuration, t: float, zeta_prev: np.ndarray | None = None
    ) -> np.ndarray:
        """ζ_d at the sample nearest t [s] of the last plan (planned first if none)."""
        plan = self._plan if self._plan is not None else self.run()
        k = int(np.clip(round(t / self.dt), 0, plan.time.size - 1))
        return plan.zeta[k].copy()

    def problem(
        self, xi0: np.ndarray | None = None, duration: float | None = None
    ) -> TrajoptProblem:
        """The transcribed problem from ξ0 over ``duration`` [s] (default: the trajectory's)."""
        xi = self.model.initial_state()[0] if xi0 is None else np.asarray(xi0, dtype=float)
        T = self.trajectory.duration if duration is None else float(duration)
        rest = np.zeros(xi.size) if self.settings.final_rest else None
        return TrajoptProblem(self.plan_model, self.trajectory, self.settings, xi, T,
                              self.secondary, final_rate=rest, current=self.current)  # fmt: skip

    def warm_start(self, problem: TrajoptProblem) -> np.ndarray:
        """The control points of the c1 plan: its samples fitted in least squares, equalities kept.

        ``min ‖S x − ξ_c1‖²  s.t.  A x = b`` over the c1 plan's samples (S the
        spline's value matrix), solved through its sparse KKT system; with
        ``warm_start = "c1_heading_held"`` the samples' ψ and q1 are ξ0's.
        """
        c1 = self._warm.run(problem.xi0, problem.spline.duration)
        self._warm_clearance = hull_clearance(self.model, c1.xi,
                                              self.settings.clearance_margin).summary()
        xi = c1.xi
        if self.settings.warm_start == "c1_heading_held":
            # ψ and q1 at ξ0's: the branch where the arm can compensate a pitch (the pitch
            # is locked once q1 turns, docs/trajopt.md "Warm start"); the SQP restores the task
            xi = xi.copy()
            xi[:, _HELD] = problem.xi0[_HELD]
            # the vehicle moved so that the end-effector's position is the reference's again
            ref = problem.trajectory.evaluate_many(problem.start_time + c1.time).position
            for k in range(xi.shape[0]):
                xi[k, :3] += ref[k] - self.model.end_effector_pose(xi[k])[1]
        S = problem.spline.matrix(c1.time, 0)
        A, b = problem.equalities
        n = S.shape[1]
        kkt = sp.bmat([[S.T @ S + 1e-10 * sp.eye(n), A.T], [A, None]], format="csc")
        rhs = np.r_[S.T @ xi.ravel(), b]
        return np.asarray(spla.spsolve(kkt, rhs)[:n])

    def run(self, xi0: np.ndarray | None = None, duration: float | None = None) -> TrajoptPlan:
        """Optimize from ξ_d(0) = ``xi0`` over ``duration`` and sample the plan every Δt."""
        t0 = time.perf_counter()
        problem = self.problem(xi0, duration)
        x0 = self.warm_start(problem)
        warm_energy = problem.evaluate(x0).predicted_energy
        result = solve_sqp(problem, x0)
        self.last_result = result
        plan = self._sample(problem, result, warm_energy, t0)
        self._plan = plan
        return plan

    def _sample(
        self, problem: TrajoptProblem, result: SQPResult, warm_energy: float, t0: float
    ) -> TrajoptPlan:
        sl = problem.spline
        n = round(sl.duration / self.dt) + 1
        t = np.arange(n) * self.dt
        c = result.x.reshape(sl.n_points, sl.size)
        xi, xd, xdd = (sl.evaluate(c, t, order) for order in (0, 1, 2))
        f, zeta, zeta_dot = point_values(
            xi, xd, xdd, point_currents(self.current, t),
            np.ascontiguousarray(self.plan_model.thrusters.B_pinv),
            *dynamics_arrays(self.plan_model),
        )  # fmt: skip
        p_e, p_ref = np.zeros((n, 3)), np.zeros((n, 3))
        e_pos, e_ori = np.zeros(n), np.zeros(n)
        for k in range(n):
            conf = Configuration.of(self.model, xi[k])
            e = self.primary.compute_error(conf, t[k])
            p_e[k], p_ref[k] = conf.position, conf.position - e[:3]
            e_pos[k], e_ori[k] = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        status, message = "ok", ""
        s = self.settings
        worst_p, worst_o = float(e_pos.max()), float(np.degrees(e_ori.max()))
        if not np.all(np.isfinite(xi)):
            status, message = "diverged", "trajopt: a non-finite plan"
        elif not result.optimal:
            status = "degraded"
            message = f"trajopt: {result.status}: {result.message}"
        elif worst_p > s.sample_position_limit or worst_o > s.sample_orientation_limit_deg:
            status = "degraded"
            message = (f"trajopt: between the points the sampled plan leaves the end-effector "
                       f"task by {1e3 * worst_p:.3f} mm, {worst_o:.3f} deg (limits "
                       f"{1e3 * s.sample_position_limit:g} mm, "
                       f"{s.sample_orientation_limit_deg:g} deg): a finer knot_spacing"
                       )  # fmt: skip
        plan = TrajoptPlan(
            variant="trajopt", time=t, xi=xi, zeta=zeta, zeta_dot=zeta_dot,
            ee_position=p_e, ee_reference=p_ref, error_position=e_pos,
            error_orientation=e_ori, alpha=np.ones(n), status=status, message=message,
            sqp_status=result.status, iterations=result.iterations, predicted_effort=f,
            predicted_energy=float(np.trapezoid(np.sum(f**2, axis=1), t)),
            warm_start_energy=warm_energy,
            collocation_energy=result.evaluation.predicted_energy,
            planning_time=time.perf_counter() - t0, declared_payload=self.payload,
            warm_start_clearance=dict(getattr(self, "_warm_clearance", {})),
        )  # fmt: skip
        # between the points the sampled plan may come closer than the margin: degraded
        plan = check_hull_clearance(plan, self.model, s.clearance_margin)
        assert plan.clearance is not None
        return replace(plan, hull_clearance=plan.clearance.summary())


def build_trajopt_planner(
    model: UVMSModel,
    config: PlannerConfig,
    settings: TrajoptSettings | None = None,
    true_payload: tuple[float, float] = (0.0, 0.0),
    xi0: np.ndarray | None = None,
) -> TrajoptPlanner:
    """The planner of ``config`` with ``settings`` (default: the defaults), payload declared.

    ``true_payload`` is the scenario's (mass [kg], net weight [N]);
    :meth:`~.settings.TrajoptSettings.declared_payload` turns it into the
    declared one.
    """
    settings = TrajoptSettings() if settings is None else settings
    payload = settings.declared_payload(*true_payload)
    return TrajoptPlanner(model, config, settings, payload, xi0)
