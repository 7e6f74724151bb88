r"""The receding-horizon variant of the trajectory optimization (planner ``rhc``, docs/receding.md).

An online reference source (:class:`~uvms_opt.sim.components.ReferenceSource`):
every K control periods it re-optimizes a window [t, t + W] of ξ_d(t) (the
:class:`~.problem.TrajoptProblem` of the whole-path planner, on that window)
from the *current reference state* and with the controller's latest
disturbance estimate δ̂ in place of a declared payload; between the updates
the reference is sampled from the current window's spline.

- **The window's start** is the reference state at t: ξ(0) and ξ̇(0) of the
  new spline equal the previous window's at t (equalities), so ξ_d and ζ_d =
  J_ξ ξ̇ are continuous across an update; with ``continuity =
  "acceleration"`` ξ̈(0) too, and ζ̇_d = J_ξ ξ̈ + J̇_ξ ξ̇ with them. The rows
  at t = 0 that the start state fixes lose their bounds (the previous window
  answered for them; :func:`_free_start_rows`). The end is free, except
  that with ``final_rest`` of ``[planner.trajopt]`` the window that reaches
  the horizon's end ends at rest, ξ̇(T) = 0, as the offline plan does; a
  window is cut at the horizon's end, and stretched to it when less than
  ``min_window`` would be left after it.
- **The disturbance.** δ̂ (6+n,) [N, N·m] is the IDC estimate of
  δ = M*ζ̇ + n* − τ in generalized coordinates (docs/model.md §9) at the
  configuration it was estimated at; the window predicts the effort
  F = B⁺(M*ζ̇ + n* − δ) along *its* configurations. ``disturbance =
  "generalized"`` (default) holds the mean of the estimates since the last
  update constant in generalized coordinates. ``"end_effector"`` reads each
  estimate as the holding task does (docs/model.md §8): a force at the
  end-effector, constant in NED, f_E = (J_{p,q}ᵀ)⁺ δ̂_q from δ̂'s joint rows at
  the reference state of its period; the mean vertical component f_z is
  carried through the window like a payload's net weight (J_p(ξ)ᵀ [0, 0, f_z]
  at each configuration of the window), the mean rest δ̂ − J_pᵀ [0, 0, f_z]
  held constant. ``"none"`` ignores δ̂ (the nominal model). The loop passes
  the estimate of the period before.
- **The warm start**: the previous window's spline over the new one — its
  control points copied where the knots line up, else its samples fitted in
  least squares with the new equalities kept — continued past its end by
  the end-effector task's closed-loop inverse kinematics. The first window
  (t = 0, the plant at rest, δ̂ = 0) is one trajopt solve warm-started from
  the closed form c1 with the ``[planner.trajopt]`` iteration cap: the
  whole-path planner's problem over [0, W] on the nominal model (no payload
  declared). Every later update stops at ``max_iterations``.
- **Statuses, per period.** An update is *accepted* when its SQP is
  ``optimal`` — or, with ``accept = "feasible"`` (the default), when it
  stopped early (``max_iterations``, ``line_search_failed``, ``qp_failed``)
  at an iterate that keeps every bound other than the end-effector task's
  (effort, ζ, ζ̇, q, θ, clearance) within ``feasibility_tolerance`` — and the
  window sampled at the planning period keeps the end-effector task within
  the trajopt settings' sample limits (1 mm, 0.1°) and every body out of
  the hull. An accepted update's period is ``ok`` (``clearance_margin``
  if a sample comes within the clearance margin, which the problem keeps at
  its collocation points only: the run is then degraded, as a trajopt plan
  is); a rejected one keeps the previous window and its period carries why
  (the SQP's status, e.g. ``max_iterations`` or ``infeasible``, or
  ``task_violated``, ``clearance_violated``, ``diverged``): the run is then
  degraded. The periods between the updates are ``ok`` from an accepted
  window, ``window_exhausted`` past its end (ξ_d, ζ_d from the warm start's
  continuation of the window, ζ̇_d = 0; :meth:`RecedingHorizon._continued`).
  Every update is an :class:`UpdateRecord` in :attr:`RecedingHorizon.updates`.
- **Recovery** (``recovery = "relax"``; default ``"none"``, as above). An SQP
  that met an infeasible QP after at least one step is judged on its last
  iterate as a ``feasible`` one. An update whose *first* QP is infeasible
  (its start, planned under an older δ̂, already asks for more than a bound,
  or the warm start's continuation does) is solved again with the bounds of
  the rows the warm start leaves — every row but the end-effector task's —
  widened to the warm start's values (:func:`_relax_to`), then again from
  that solution with the bounds back: if the second is accepted, the period
  is ``ok`` (its message says it was recovered); else the relaxed window,
  judged on the widened bounds, is kept if accepted, its period ``relaxed``
  (the run degraded) and its message naming the rows widened most.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...exceptions import ParameterError
from ...model.uvms import UVMSModel
from ..config import PlannerConfig
from ..planner import Plan, check_hull_clearance
from ..tasks import Configuration
from .clearance import HullGeometry, hull_clearance
from .kernels import dynamics_arrays, point_currents, point_values
from .planner import TrajoptPlanner
from .problem import TrajoptProblem
from .settings import TrajoptSettings
from .sqp import SQPResult, solve_sqp
from .table import TableSettings

__all__ = [
    "DISTURBANCE_MODELS",
    "RecedingHorizon",
    "RecedingPlan",
    "RecedingSettings",
    "UpdateRecord",
    "build_receding_horizon",
    "disturbance_split",
    "update_summary",
]

DISTURBANCE_MODELS = ("generalized", "end_effector", "none")
"""How δ̂ enters a window (module docstring)."""
ACCEPT = ("optimal", "feasible")
"""Which updates replace the window (module docstring)."""
CONTINUITY = ("velocity", "acceleration")
"""What a new window keeps of the reference state at its start (module docstring)."""
RECOVERY = ("none", "relax")
"""What an update whose SQP meets an infeasible QP does (module docstring)."""

_FIELD = "planner.rhc"
_ROLL = 3
_FREE_ROW = 1e6
"""|bound| of a lifted row (:func:`_free_start_rows`), in scaled units."""
_SPLIT_RCOND = 0.05
"""Relative cut-off of J_{p,q}'s singular values in :func:`disturbance_split`."""
_NULL_DECAY = 0.5
"""τ [s] of the continuation's self-motion, ξ̇_end's null-space part × e^{−(t − t_end)/τ}."""
_EXTENSION_GAIN = 5.0
"""k [1/s] of the warm start's continuation past the previous window
(:meth:`RecedingHorizon._shifted`)."""

# name: (low, high, integer, unit)
_RANGES: dict[str, tuple[float, float, bool, str]] = {
    "window": (0.2, 600.0, False, "s"),
    "period": (1, 100_000, True, "control periods"),
    "max_iterations": (1, 500, True, "SQP iterations per update"),
    "min_window": (0.1, 600.0, False, "s"),
    "feasibility_tolerance": (1e-12, 1.0, False, "scaled rows"),
}


@dataclass(frozen=True)
class RecedingSettings(TableSettings):
    """How the receding horizon re-plans (``[planner.rhc]``).

    The window's transcription, weights and bounds are ``[planner.trajopt]``'s.

    Attributes
    ----------
    window
        W, the length of each re-optimized window [s].
    period
        K: a window is re-optimized every K control periods.
    max_iterations
        SQP iterations at most in one update (the first window: the
        ``[planner.trajopt]`` cap).
    min_window
        No window shorter than this [s]: one that would leave less after it
        is stretched to the trajectory's end, and no update starts closer to
        the end than this.
    disturbance
        How δ̂ enters the window (:data:`DISTURBANCE_MODELS`).
    accept
        ``optimal``: only a KKT point replaces the window; ``feasible``: also
        an iterate within ``feasibility_tolerance`` on every row.
    feasibility_tolerance
        The largest scaled row excess of an accepted ``feasible`` iterate.
    continuity
        ``velocity``: a window starts at the reference's ξ and ξ̇ (ξ_d and ζ_d
        continuous); ``acceleration``: at its ξ̈ too (ζ̇_d continuous as well).
    recovery
        ``none``: an update whose SQP meets an infeasible QP is rejected;
        ``relax``: its last iterate is judged as a ``feasible`` one, and one
        whose first QP is infeasible is solved again with the bounds the warm
        start leaves widened to it, then with the bounds back from there
        (:meth:`RecedingHorizon._recover`; the period ``relaxed`` when only the
        first is accepted).
    """

    TABLE = _FIELD

    window: float = 4.0
    period: int = 25
    max_iterations: int = 5
    min_window: float = 1.0
    disturbance: str = "generalized"
    accept: str = "feasible"
    feasibility_tolerance: float = 1e-3
    continuity: str = "velocity"
    recovery: str = "none"

    def __post_init__(self) -> None:
        for name, (low, high, integer, unit) in _RANGES.items():
            value = getattr(self, name)
            kind = "an integer" if integer else "a number"
            ok_type = isinstance(value, (int, np.integer)) if integer else isinstance(
                value, (int, float, np.integer, np.floating)
            )  # fmt: skip
            if isinstance(value, bool) or not ok_type:
                raise ParameterError(f"{_FIELD}.{name}", f"expected {kind}, got {value!r}")
            if not (math.isfinite(float(value)) and low <= float(value) <= high):
                raise ParameterError(
                    f"{_FIELD}.{name}", f"must be in [{low:g}, {high:g}] [{unit}], got {value!r}"
                )
        if self.min_window > self.window:
            raise ParameterError(
                f"{_FIELD}.min_window",
                f"must be in [0.1, window = {self.window:g}] [s], got {self.min_window!r}",
            )
        for name, choices in (
            ("disturbance", DISTURBANCE_MODELS), ("accept", ACCEPT), ("continuity", CONTINUITY),
            ("recovery", RECOVERY),
        ):  # fmt: skip
            if getattr(self, name) not in choices:
                raise ParameterError(
                    f"{_FIELD}.{name}",
                    f"expected one of {list(choices)}, got {getattr(self, name)!r}",
                )

    def check_period(self, dt: float) -> None:
        """Refuse a window shorter than K Δt + ``min_window`` (an update must land in it)."""
        need = self.period * dt + self.min_window
        if self.window < need - 1e-12:
            raise ParameterError(
                f"{_FIELD}.window",
                f"must be ≥ period · dt + min_window = {need:g} [s] (dt = {dt:g} s), "
                f"got {self.window!r}",
            )


@dataclass(frozen=True)
class UpdateRecord:
    """One re-optimization of the window.

    Attributes
    ----------
    step, time
        The control period k and t_k [s] it ran at.
    window
        The window's length [s].
    accepted
        Whether it replaced the window.
    status
        The period's planner status (``ok`` if accepted, else why).
    sqp_status, iterations
        The SQP's status and iterations.
    solve_time
        Wall time of the update [s]: the problem, the warm start, the SQP, the sampling.
    max_violation
        The largest scaled row excess of the SQP's last iterate.
    max_bound_violation
        The same over the rows other than the end-effector task's (the effort,
        ζ, ζ̇, q, θ and clearance bounds).
    max_error_position, max_error_orientation
        The sampled window's largest end-effector errors [m], [rad].
    predicted_energy
        Σ w_i ‖F_i‖² of the window at its collocation points [N²·s].
    ee_force_down
        f_z, the vertical end-effector force read from δ̂ [N] (0 unless
        ``disturbance = "end_effector"``).
    message
        The SQP's message, or why the window was rejected.
    disturbance
        δ_rest (6+n,) [N, N·m], the wrench the window held constant (the mean
        δ̂ with ``generalized``; what f_z leaves of it with ``end_effector``).
    """

    step: int
    time: float
    window: float
    accepted: bool
    status: str
    sqp_status: str
    iterations: int
    solve_time: float
    max_violation: float
    max_bound_violation: float
    max_error_position: float
    max_error_orientation: float
    predicted_energy: float
    ee_force_down: float
    message: str = ""
    disturbance: tuple[float, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The record as a dict."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class _Window:
    """An accepted window: its spline's control points and its samples at the planning period."""

    start: float
    problem: TrajoptProblem
    control: np.ndarray
    time: np.ndarray  # absolute sample times (n,)
    xi: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    status: str = "ok"
    first_step: int = 0

    @property
    def end(self) -> float:
        return self.start + self.problem.spline.duration


def disturbance_split(
    model: UVMSModel, xi: np.ndarray, delta_hat: np.ndarray
) -> tuple[float, np.ndarray]:
    """(f_z [N], δ_rest (6+n,)): δ̂ as a vertical end-effector force and a remainder.

    f_E = (J_{p,q}ᵀ)⁺ δ̂_q from δ̂'s joint rows at ξ (the holding task's reading,
    docs/model.md §8), f_z its NED-down component, δ_rest = δ̂ − J_pᵀ [0, 0, f_z]:
    δ̂ = J_p(ξ)ᵀ [0, 0, W] (a payload's net weight W at the end-effector) gives
    (W, 0). Near a singular J_{p,q} the directions of its singular values below
    :data:`_SPLIT_RCOND` σ_max are dropped (the estimate's noise there would
    read as a force of hundreds of N).
    """
    _, _, J = model.pose_and_jacobian(np.asarray(xi, dtype=float))
    J_p = J[:3]
    f_e = np.linalg.lstsq(J_p[:, 6:].T, np.asarray(delta_hat, float)[6:], rcond=_SPLIT_RCOND)[0]
    f_z = float(f_e[2])
    return f_z, np.asarray(delta_hat, float) - J_p.T @ np.array([0.0, 0.0, f_z])


def _free_start_rows(problem: TrajoptProblem) -> None:
    """Lift the bounds of the rows at the window's first point that its start state fixes.

    ξ(0) and ξ̇(0) given fix the end-effector error, ζ, q, θ and the
    clearances at t = 0 (and, with ξ̈(0) given too, the effort and ζ̇): the
    QP cannot move them. Kept with their bounds they would make the QP
    infeasible whenever the start state is outside a box it was only required
    to meet at the previous window's collocation points (between them the
    end-effector error may reach the sample limits), and degenerate (zero
    slack) when it lies on one; the previous window answered for them.
    """
    n = problem.rows_per_point
    m = problem.size
    n_in = problem.f_scale.size
    fixed = np.ones(n, dtype=bool)
    if problem.xi_ddot0 is None:  # ξ̈(0) free: the effort and ζ̇ rows keep their bounds
        fixed[6 : 6 + n_in] = False
        fixed[6 + n_in + m : 6 + n_in + 2 * m] = False
    lower, upper = problem.lower.copy(), problem.upper.copy()
    lower[:n][fixed], upper[:n][fixed] = -_FREE_ROW, _FREE_ROW
    problem.lower, problem.upper = lower, upper


@dataclass(frozen=True, eq=False)
class RecedingPlan(Plan):
    """The receding horizon run offline (δ̂ = 0): its samples and every update's record.

    Attributes
    ----------
    updates
        One :class:`UpdateRecord` per window (the first at t = 0 included).
    settings
        The ``[planner.rhc]`` settings it ran with (JSON-ready).
    """

    updates: tuple[UpdateRecord, ...] = ()
    settings: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The closed form's summary and the updates' counts and times (JSON-ready)."""
        out = super().summary()
        out["rhc"] = update_summary(self.updates, self.settings)
        return out


def update_summary(updates: tuple[UpdateRecord, ...] | list[UpdateRecord],
                   settings: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """The updates' counts, statuses and times (the first window apart), JSON-ready."""
    later = list(updates[1:])
    times = np.array([u.solve_time for u in later])
    iterations = [u.iterations for u in later]
    rejected = [u for u in later if not u.accepted]
    return {
        "settings": dict(settings),
        "n_updates": len(later),
        "n_accepted": len(later) - len(rejected),
        "n_optimal": sum(u.sqp_status == "optimal" for u in later),
        "statuses": _counts(u.status for u in later),
        "sqp_statuses": _counts(u.sqp_status for u in later),
        "first_rejected": rejected[0].as_dict() if rejected else None,
        "update_time_median_s": float(np.median(times)) if times.size else float("nan"),
        "update_time_max_s": float(times.max()) if times.size else float("nan"),
        "iterations_median": float(np.median(iterations)) if later else float("nan"),
        "first_window": updates[0].as_dict() if updates else None,
    }


class RecedingHorizon:
    """The receding-horizon trajectory optimization as a reference source (module docstring).

    Parameters
    ----------
    planner
        The trajectory-optimization planner on the nominal model, no payload
        declared (its tasks, trajectory and c1 warm start).
    settings
        The receding horizon's settings.
    xi0
        ξ_d(0) (6+n,) [m, rad]; the plant starts there at rest.
    duration
        Horizon [s]; None: the trajectory's.

    Attributes
    ----------
    updates
        One :class:`UpdateRecord` per window so far (the first, at t = 0, included).
    window
        The window the reference is sampled from.
    """

    def __init__(
        self,
        planner: TrajoptPlanner,
        settings: RecedingSettings,
        xi0: np.ndarray,
        duration: float | None = None,
    ) -> None:
        self.planner = planner
        self.settings = settings
        self.trajectory = planner.trajectory
        self.dt = planner.dt
        settings.check_period(self.dt)
        self.duration = self.trajectory.duration if duration is None else float(duration)
        self.time = np.arange(round(self.duration / self.dt) + 1) * self.dt
        self.xi0 = np.array(xi0, dtype=float)
        self.model = planner.model
        self.window_settings = planner.settings.with_changes(max_iterations=settings.max_iterations)
        self.updates: list[UpdateRecord] = []
        self._deltas: list[tuple[np.ndarray, np.ndarray]] = []
        self._last_xi = self.xi0.copy()
        self._b_pinv = np.ascontiguousarray(self.model.thrusters.B_pinv)
        self._keep = np.array([c for c in range(self.xi0.size) if c != _ROLL])
        self._errors = (0.0, 0.0)
        self._hull = HullGeometry.of(self.model)
        self._tail: tuple[_Window, np.ndarray, float, np.ndarray] | None = None
        record, window, candidate = self._solve(
            0, 0.0, self.xi0, np.zeros_like(self.xi0), None, (0.0, np.zeros_like(self.xi0)),
            None, planner.settings,
        )  # fmt: skip
        if window is None:  # no previous window to keep: run on it, its periods say why
            window = replace(candidate, status=record.status)
        self.window: _Window = window

    # ------------------------------------------------------------------ the loop's side
    def reference(self, k: int, t: float, delta_hat: np.ndarray) -> Any:
        """The planned state at sample k; every K-th period (k > 0) re-optimizes first.

        The period of an update carries its status (``ok`` if accepted, else
        why); the others the window's (``ok`` unless the first window was
        rejected); past the window's end ``window_exhausted``, ξ_d and ζ_d from
        the window's continuation (:meth:`_continued`), ζ̇_d = 0.
        """
        from ...sim.components import PlannedState  # local: sim imports planning

        # δ̂ of the period before, estimated near the reference state handed out then
        self._deltas.append((np.asarray(delta_hat, dtype=float), self._last_xi))
        status = None
        s = self.settings
        if k > 0 and k % s.period == 0 and self.duration - t >= s.min_window - 1e-9:
            status = self._update(k, t)
        w = self.window
        j = round((t - w.start) / self.dt)
        if j >= w.time.size:
            xi, xi_dot = self._continued(t)
            self._last_xi = xi
            zeta = self.model.state_transform(xi) @ xi_dot
            return PlannedState(xi, zeta, np.zeros_like(zeta), status or "window_exhausted")
        self._last_xi = w.xi[j]
        return PlannedState(w.xi[j], w.zeta[j], w.zeta_dot[j], status or w.status)

    def offline_plan(self) -> RecedingPlan:
        """The receding horizon run over the whole horizon with δ̂ = 0 (on a fresh copy).

        ``ok`` when every period is; else ``degraded``, the message counting
        the periods that are not and naming the first. Its hull clearance is
        checked like every plan's (:func:`~..planner.check_hull_clearance`).
        """
        other = RecedingHorizon(self.planner, self.settings, self.xi0, self.duration)
        n = self.time.size
        m = self.xi0.size
        xi, zeta, zeta_dot = np.zeros((n, m)), np.zeros((n, m)), np.zeros((n, m))
        statuses = []
        zero = np.zeros(m)
        for k, t in enumerate(self.time):
            p = other.reference(k, float(t), zero)
            xi[k], zeta[k], zeta_dot[k] = p.xi, p.zeta, p.zeta_dot
            statuses.append(p.status)
        p_e, p_ref = np.zeros((n, 3)), np.zeros((n, 3))
        e_pos, e_ori = np.zeros(n), np.zeros(n)
        for k in range(n):
            conf = Configuration.of(self.model, xi[k])
            e = self.planner.primary.compute_error(conf, float(self.time[k]))
            p_e[k], p_ref[k] = conf.position, conf.position - e[:3]
            e_pos[k], e_ori[k] = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        bad = [(k, x) for k, x in enumerate(statuses) if x not in ("ok", "optimal")]
        status = "ok" if not bad else "degraded"
        message = "" if not bad else (
            f"rhc: {len(bad)} of {n} periods not clean ({bad[0][1]} first, at t = "
            f"{self.time[bad[0][0]]:.2f} s)"
        )  # fmt: skip
        plan = RecedingPlan(
            variant="rhc", time=self.time.copy(), xi=xi, zeta=zeta, zeta_dot=zeta_dot,
            ee_position=p_e, ee_reference=p_ref, error_position=e_pos,
            error_orientation=e_ori, alpha=np.ones(n), status=status, message=message,
            updates=tuple(other.updates), settings=self.settings.to_record(),
        )  # fmt: skip
        return check_hull_clearance(plan, self.model, self.planner.settings.clearance_margin)

    def summary(self) -> dict[str, Any]:
        """The updates' counts, statuses and times so far (:func:`update_summary`)."""
        return update_summary(self.updates, self.settings.to_record())

    def status_note(self) -> str:
        """Why the run's updates were not clean, in one phrase ("" if every one was accepted)."""
        later = self.updates[1:]
        rejected = [u for u in later if not u.accepted]
        first = self.updates[0] if self.updates else None
        parts = []
        if first is not None and not first.accepted:
            parts.append(f"rhc: the first window is {first.status}: {first.message}")
        if rejected:
            u = rejected[0]
            parts.append(f"rhc: {len(rejected)} of {len(later)} updates rejected "
                         f"({u.status} first, at t = {u.time:.2f} s)")  # fmt: skip
        return "; ".join(parts)

    # ------------------------------------------------------------------ the updates
    def _update(self, k: int, t: float) -> str:
        """Re-optimize from the reference state at t with the mean δ̂ since the last update."""
        old = self.window
        if t > old.end + 1e-9:  # past its end: from the continuation the loop was handed
            xi, xi_dot = self._continued(t)
            state = [xi, xi_dot, np.zeros_like(xi)]
        else:
            tau = np.array([t - old.start])
            sl = old.problem.spline
            state = [sl.evaluate(old.control, tau, order)[0] for order in (0, 1, 2)]
        disturbance = self._estimate()
        self._deltas.clear()
        xi_ddot = state[2] if self.settings.continuity == "acceleration" else None
        record, window, _ = self._solve(k, t, state[0], state[1], xi_ddot, disturbance, old,
                                        self.window_settings)  # fmt: skip
        if window is not None:
            self.window = window
        return record.status

    def _continued(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(ξ, ξ̇) (6+n,) at t past the window's end: the continuation of :meth:`_shifted`.

        Integrated one planning period at a time from the window's end (kept
        between calls), so that a run whose updates are rejected keeps
        following the end-effector task instead of stopping.
        """
        w = self.window
        if self._tail is None or self._tail[0] is not w:
            osl = w.problem.spline
            end = np.array([osl.duration])
            xi0 = osl.evaluate(w.control, end, 0)[0].copy()
            rate = osl.evaluate(w.control, end, 1)[0][self._keep]
            self._tail = (w, xi0, w.end, rate)
        _, xi, t_k, rate = self._tail
        while t_k < t - 1e-9:
            h = min(self.dt, t - t_k)
            decay = math.exp(-(t_k - w.end) / _NULL_DECAY)
            xi = xi + h * self._extension_rate(xi, t_k, decay * rate)
            t_k += h
        self._tail = (w, xi, t_k, rate)
        decay = math.exp(-(t_k - w.end) / _NULL_DECAY)
        return xi, self._extension_rate(xi, t_k, decay * rate)

    def _window_length(self, t: float) -> float:
        s = self.settings
        left = self.duration - t
        if left - s.window < s.min_window:
            return left
        return s.window

    def _solve(
        self,
        k: int,
        t: float,
        xi: np.ndarray,
        xi_dot: np.ndarray,
        xi_ddot: np.ndarray | None,
        disturbance: tuple[float, np.ndarray],
        old: _Window | None,
        trajopt: TrajoptSettings,
    ) -> tuple[UpdateRecord, _Window | None, _Window]:
        """(the record, the window if accepted else None, the candidate window) of one solve.

        ``disturbance`` is (f_z [N], δ_rest (6+n,)) of :meth:`_estimate`.
        """
        t0 = time.perf_counter()
        f_z, rest = disturbance
        model = self._window_model(f_z)
        length = self._window_length(t)
        # the window that reaches the horizon's end ends at rest with ``final_rest``, as the plan
        last = t + length >= self.duration - 1e-9
        final = np.zeros_like(xi) if trajopt.final_rest and last else None
        problem = TrajoptProblem(
            model, self.trajectory, trajopt, xi, length, self.planner.secondary,
            start_time=t, initial_rate=xi_dot, initial_acceleration=xi_ddot, disturbance=rest,
            final_rate=final,
        )  # fmt: skip
        if old is not None:
            _free_start_rows(problem)
        x0 = self.planner.warm_start(problem) if old is None else self._shifted(problem, old, t)
        result = solve_sqp(problem, x0)
        relaxed, judged = "", None
        if (
            self.settings.recovery == "relax"
            and old is not None
            and result.status == "infeasible"
            and len(result.iterations) <= 1
        ):
            judged, result, relaxed = self._recover(problem, x0, t, model, k)
        if judged is None:
            window = self._sampled(problem, result, t, model, k)
            judged = (window, *self._judge(problem, result, window))
        window, accepted, status, message = judged
        if relaxed and accepted:
            status, message = "relaxed", f"rhc: bounds relaxed to the warm start: {relaxed}"
        bounds = _bound_violation(problem, result.evaluation.rows)
        record = UpdateRecord(
            step=k, time=t, window=length, accepted=accepted, status=status,
            sqp_status=result.status, iterations=len(result.iterations),
            solve_time=time.perf_counter() - t0,
            max_violation=result.evaluation.max_violation, max_bound_violation=bounds,
            max_error_position=float(self._errors[0]),
            max_error_orientation=float(self._errors[1]),
            predicted_energy=result.evaluation.predicted_energy, ee_force_down=f_z,
            message=message, disturbance=tuple(float(v) for v in rest),
        )  # fmt: skip
        self.updates.append(record)
        return record, (window if accepted else None), window

    def _recover(
        self, problem: TrajoptProblem, x0: np.ndarray, t: float, model: UVMSModel, k: int
    ) -> tuple[tuple[_Window, bool, str, str] | None, SQPResult, str]:
        """An update whose first QP is infeasible, with ``recovery = "relax"`` (module docstring).

        Solved with the rows the warm start leaves widened to it (:func:`_relax_to`),
        then from that solution with the bounds back: (the judged window, its
        acceptance, status and message) if the second is accepted (``relaxed`` ""),
        else None with the relaxed solution and the widened rows (the problem keeps
        the widened bounds, which the relaxed window is judged on).
        """
        bounds0 = (problem.lower, problem.upper)
        relaxed = _relax_to(problem, x0)
        result = solve_sqp(problem, x0)
        if not relaxed or not np.all(np.isfinite(result.x)):
            return None, result, relaxed
        wide = (problem.lower, problem.upper)
        problem.lower, problem.upper = bounds0
        restored = solve_sqp(problem, result.x)
        window = self._sampled(problem, restored, t, model, k)
        accepted, status, message = self._judge(problem, restored, window)
        if accepted:
            note = f"rhc: recovered through bounds relaxed to the warm start; {message}"
            return (window, accepted, status, note), restored, ""
        problem.lower, problem.upper = wide
        return None, result, relaxed

    def _estimate(self) -> tuple[float, np.ndarray]:
        """(f_z [N], δ_rest (6+n,)): the estimates since the last update, read by the mode.

        ``end_effector``: each δ̂ split at the reference state it was estimated
        near (:func:`disturbance_split`), f_z and δ_rest the means of the
        parts; ``generalized``: (0, the mean δ̂); ``none``: (0, 0).
        """
        mode = self.settings.disturbance
        pairs = self._deltas[-self.settings.period :]
        zero = np.zeros_like(self.xi0)
        if mode == "none" or not pairs:
            return 0.0, zero
        deltas = np.array([d for d, _ in pairs])
        if mode == "generalized":
            return 0.0, deltas.mean(axis=0)
        if not np.any(deltas):
            return 0.0, zero
        parts = [disturbance_split(self.model, xi, d) for d, xi in pairs]
        return float(np.mean([f for f, _ in parts])), np.mean([r for _, r in parts], axis=0)

    def _window_model(self, f_z: float) -> UVMSModel:
        """The nominal model with f_z [N] more net weight at the end-effector (0: itself)."""
        m = self.model
        if f_z == 0.0:
            return m
        params = m.params.with_payload(m.params.payload.mass, m.params.payload.net_weight + f_z)
        return UVMSModel(params, m.options)

    def _shifted(self, problem: TrajoptProblem, old: _Window, t: float) -> np.ndarray:
        """The previous window over the new one, fitted in least squares, equalities kept.

        Past the previous window's end its path is continued by the end-effector
        task's closed-loop inverse kinematics in ξ̇ (the roll held): ξ̇ =
        J_x⁺(ẋ_Ed − k e_E) + (I − J_x⁺J_x) ξ̇_end, J_x = J J_ξ without the roll
        column, k = :data:`_EXTENSION_GAIN`; it starts with the window's last
        null-space velocity ξ̇_end, so the continuation has no jump in ξ̇ (a
        closed form continuation that resets the self-motion jumps, and the
        predicted effort of the jump leaves the bounds by several times), and
        lets it decay with :data:`_NULL_DECAY`: a warm start for the window's
        end, not a plan of it.
        """
        sl = problem.spline
        n = math.floor(sl.duration / self.dt + 1e-9) + 1
        tau = np.arange(n) * self.dt
        osl = old.problem.spline
        local = t + tau - old.start
        inside = local <= osl.duration + 1e-9
        target = np.empty((n, sl.size))
        target[inside] = osl.evaluate(old.control, local[inside], 0)
        if not inside.all():
            end = np.array([osl.duration])
            xi = osl.evaluate(old.control, end, 0)[0].copy()
            rate = osl.evaluate(old.control, end, 1)[0][self._keep]
            t_k = old.end
            for j in np.flatnonzero(~inside):
                t_j = t + float(tau[j])
                while t_k < t_j - 1e-9:  # Euler on the CLIK ξ̇ up to this sample
                    h = min(self.dt, t_j - t_k)
                    decay = math.exp(-(t_k - old.end) / _NULL_DECAY)
                    xi = xi + h * self._extension_rate(xi, t_k, decay * rate)
                    t_k += h
                target[j] = xi
        copied = self._aligned(problem, old, t)
        if copied is not None:  # the overlap exactly, the continuation's control points fitted
            B = sl.scalar_matrix(tau, 0).tocsc()
            n_c = copied.shape[0]
            x = np.empty((sl.n_points, sl.size))
            x[:n_c] = copied
            if n_c < sl.n_points:
                rest = target - B[:, :n_c] @ copied
                B_z = B[:, n_c:]
                normal = (B_z.T @ B_z + 1e-10 * sp.eye(B_z.shape[1])).tocsc()
                x[n_c:] = spla.spsolve(normal, B_z.T @ rest).reshape(-1, sl.size)
                x[n_c:, _ROLL] = self.xi0[_ROLL]  # the roll held (the fit of a constant is it)
            if problem.xi_dot_final is not None:  # at rest at its end: the least change that is
                A, b = problem.equalities
                r = b - A @ x.ravel()
                gram = (A @ A.T + 1e-12 * sp.eye(A.shape[0])).tocsc()
                return x.ravel() + A.T @ spla.spsolve(gram, r)
            return x.ravel()
        S = sl.matrix(tau, 0)
        A, b = problem.equalities
        n_x = S.shape[1]
        kkt = sp.bmat([[S.T @ S + 1e-10 * sp.eye(n_x), A.T], [A, None]], format="csc")
        rhs = np.r_[S.T @ target.ravel(), b]
        return np.asarray(spla.spsolve(kkt, rhs)[:n_x])

    @staticmethod
    def _aligned(problem: TrajoptProblem, old: _Window, t: float) -> np.ndarray | None:
        """The previous window's control points that carry over unchanged, or None.

        When the new window starts on a knot of the previous one and has its
        knot interval, the previous spline on the overlap is the new one's with
        the control points c_{j0}, c_{j0+1}, … (j0 = (t − start)/h): copied,
        the warm start keeps every row the previous window kept there.
        """
        sl, osl = problem.spline, old.problem.spline
        j0 = (t - old.start) / osl.h
        if abs(j0 - round(j0)) > 1e-6 or abs(sl.h - osl.h) > 1e-9 * osl.h:
            return None
        j0 = round(j0)
        n_c = min(osl.n_points - j0, sl.n_points)
        if n_c < 3:
            return None
        return np.array(old.control[j0 : j0 + n_c], dtype=float)

    def _extension_rate(self, xi: np.ndarray, t: float, null_rate: np.ndarray) -> np.ndarray:
        """ξ̇ (6+n,) of the continuation at (ξ, t): the CLIK of :meth:`_shifted`, roll rate 0."""
        conf = Configuration.of(self.model, xi)
        e = self.planner.primary.compute_error(conf, t)
        v = self.trajectory.evaluate(min(t, self.trajectory.duration)).velocity
        j_x = (conf.jacobian @ self.model.state_transform(xi))[:, self._keep]
        j_pinv = np.linalg.pinv(j_x)
        rate = j_pinv @ (v - _EXTENSION_GAIN * e) + null_rate - j_pinv @ (j_x @ null_rate)
        out = np.zeros_like(xi)
        out[self._keep] = rate
        return out

    def _sampled(
        self, problem: TrajoptProblem, result: SQPResult, t: float, model: UVMSModel, k: int
    ) -> _Window:
        """The window's spline at the planning period: ξ_d, ζ_d, ζ̇_d, and its task errors."""
        sl = problem.spline
        n = math.floor(sl.duration / self.dt + 1e-9) + 1
        tau = np.arange(n) * self.dt
        c = result.x.reshape(sl.n_points, sl.size)
        xi, xd, xdd = (sl.evaluate(c, tau, order) for order in (0, 1, 2))
        still = point_currents(None, tau)  # ζ and ζ̇ do not depend on the current
        _, zeta, zeta_dot = point_values(xi, xd, xdd, still, self._b_pinv,
                                         *dynamics_arrays(model))  # fmt: skip
        e_pos = e_ori = 0.0
        if np.all(np.isfinite(xi)):
            for j in range(n):
                conf = Configuration.of(self.model, xi[j])
                e = self.planner.primary.compute_error(conf, t + float(tau[j]))
                e_pos = max(e_pos, float(np.linalg.norm(e[:3])))
                e_ori = max(e_ori, float(np.linalg.norm(e[3:])))
        else:
            e_pos = e_ori = float("inf")
        self._errors = (e_pos, e_ori)
        return _Window(t, problem, c, t + tau, xi, zeta, zeta_dot, "ok", k)

    def _judge(
        self, problem: TrajoptProblem, result: SQPResult, window: _Window
    ) -> tuple[bool, str, str]:
        """(accepted, the period's status, message) of an update (module docstring)."""
        s, ts = self.settings, self.window_settings
        e_pos, e_ori = self._errors
        if not (np.all(np.isfinite(window.xi)) and np.all(np.isfinite(window.zeta_dot))):
            return False, "diverged", "rhc: a non-finite window"
        if not result.optimal:
            bounds = _bound_violation(problem, result.evaluation.rows)
            stuck = result.status == "infeasible" and not (
                s.recovery == "relax" and len(result.iterations) > 1
            )  # with ``relax`` the iterate an infeasible QP stopped at is judged as the others
            if s.accept != "feasible" or stuck:
                return False, result.status, f"rhc: {result.status}: {result.message}"
            if not bounds <= s.feasibility_tolerance:
                return False, result.status, (
                    f"rhc: {result.status}: a bound exceeded by {bounds:.2e} (scaled) > "
                    f"feasibility_tolerance; {result.message}"
                )  # fmt: skip
        e_deg = math.degrees(e_ori)
        if e_pos > ts.sample_position_limit or e_deg > ts.sample_orientation_limit_deg:
            return False, "task_violated", (
                f"rhc: the sampled window leaves the end-effector task by "
                f"{1e3 * e_pos:.3f} mm, {e_deg:.3f} deg"
            )  # fmt: skip
        clearance = hull_clearance(self.model, window.xi, ts.clearance_margin, window.time,
                                   self._hull)  # fmt: skip
        hull = clearance.violations()
        if hull and clearance.minimum < 0.0:  # a body inside the hull: rejected
            return False, "clearance_violated", "rhc: hull clearance: " + ", ".join(hull)
        if hull:  # within the margin between the points only: kept, the period says so
            return True, "clearance_margin", "rhc: hull clearance: " + ", ".join(hull)
        return True, "ok", result.message


def _relax_to(problem: TrajoptProblem, x: np.ndarray, count: int = 3) -> str:
    """Widen the bounds of the rows other than the end-effector task's that x leaves, to x's.

    The QP from x then admits d = 0 in them (x keeps the equalities): an update
    whose first QP is infeasible because its start, planned under an older δ̂,
    already asks for more than a bound. Returns the ``count`` rows widened most
    with their excess (scaled), or "" if none is.
    """
    rows = problem.evaluate(x).rows
    n = problem.rows_per_point
    over = np.maximum(rows - problem.upper, 0.0)
    under = np.maximum(problem.lower - rows, 0.0)
    over.reshape(-1, n)[:, :6] = 0.0
    under.reshape(-1, n)[:, :6] = 0.0
    excess = over + under
    if not np.any(excess > 0.0):
        return ""
    pad = problem.settings.feasibility_tolerance
    problem.upper = problem.upper + np.where(over > 0.0, over + pad, 0.0)
    problem.lower = problem.lower - np.where(under > 0.0, under + pad, 0.0)
    labels = problem.row_labels()
    order = np.argsort(excess)[::-1][:count]
    return ", ".join(f"{labels[i]} (by {excess[i]:.3g})" for i in order if excess[i] > 0.0)


def _bound_violation(problem: TrajoptProblem, rows: np.ndarray) -> float:
    """The largest scaled excess of the rows other than the end-effector task's (0 if none)."""
    excess = np.maximum(rows - problem.upper, 0.0) + np.maximum(problem.lower - rows, 0.0)
    return float(excess.reshape(-1, problem.rows_per_point)[:, 6:].max(initial=0.0))


def _counts(items: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for x in items:
        out[x] = out.get(x, 0) + 1
    return dict(sorted(out.items()))


def build_receding_horizon(
    model: UVMSModel,
    config: PlannerConfig,
    trajopt: TrajoptSettings | None,
    settings: RecedingSettings | None,
    xi0: np.ndarray,
    duration: float | None = None,
) -> RecedingHorizon:
    """The receding horizon on the nominal ``model`` (no payload declared: δ̂ stands for it)."""
    trajopt = TrajoptSettings() if trajopt is None else trajopt
    settings = RecedingSettings() if settings is None else settings
    planner = TrajoptPlanner(model, config, trajopt, (0.0, 0.0), xi0)
    return RecedingHorizon(planner, settings, xi0, duration)
