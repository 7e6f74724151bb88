"""How the shipped HQP stacks are described: the ``[planner.hqp]`` table, the solver settings.

:class:`HQPSettings` is what a scenario's ``[planner.hqp]`` table holds (the
stack's tasks, limits and the solver); :func:`~.planner.build_hqp_planner`
translates it into task and limit objects. :class:`SolverSettings` is the part
the solve needs, for a planner put together from objects.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ...exceptions import ParameterError
from ...qp import DEFAULT_BACKEND, check_backend
from ..closed_form import RCOND, WReading
from ..config import PlannerConfig
from ..limits.velocity import DEFAULT_V_MAX
from ..tasks.regularization import default_metric

__all__ = [
    "MODES",
    "ROLL_MODES",
    "SECONDARY_FORMS",
    "HQPSettings",
    "SolverSettings",
    "closed_form_equivalent",
    "hqp_metric",
    "settings_from_table",
]

MODES = ("strict", "weighted")
ROLL_MODES = ("fixed", "task")
SECONDARY_FORMS = ("task", "closed_form")

_SOLVER_FIELDS = ("mode", "backend", "native", "shortcut", "relax", "rcond", "reg", "tolerance",
                  "weight_base")  # fmt: skip


@dataclass(frozen=True)
class SolverSettings:
    """How the hierarchical QP solves a built stack (:func:`~.solve.solve_stack`).

    Attributes
    ----------
    mode
        ``"strict"`` (a cascade of QPs, default) or ``"weighted"`` (one QP).
    backend
        QP backend by name (:func:`uvms_opt.qp.available_backends`); default daqp.
    native
        With ``backend="daqp"``, call daqp's own API on the built problem
        (:func:`uvms_opt.qp.daqp_native.solve_daqp`) instead of qpsolvers.
    shortcut
        Before calling the backend on a built QP, try its unconstrained
        minimizer ``−P^{-1}q``: if it satisfies every row it *is* the optimum
        (convexity), and the backend is only asked when a row binds.
    relax
        Relax infeasible hard constraints by slacks (else report ``"infeasible"``).
    rcond
        Relative singular-value cut of the level ranks.
    reg
        μ / s_1²: definiteness of a level's P on the directions it leaves free.
    tolerance
        Largest constraint violation accepted from a backend.
    weight_base
        Weighted mode: level k (0 = top) of L gets ``weight_base**(L − 1 − k)``.
    """

    mode: str = "strict"
    backend: str = DEFAULT_BACKEND
    native: bool = True
    shortcut: bool = True
    relax: bool = True
    rcond: float = RCOND
    reg: float = 1e-6
    tolerance: float = 1e-6
    weight_base: float = 10.0

    def __post_init__(self) -> None:
        _check_solver(self, "solver")

    def replace(self, **changes: Any) -> SolverSettings:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)


def _check_solver(s: Any, prefix: str) -> None:
    if s.mode not in MODES:
        raise ParameterError(f"{prefix}.mode", f"expected one of {list(MODES)}, got {s.mode!r}")
    check_backend(s.backend)
    for name in ("rcond", "reg", "tolerance", "weight_base"):
        value = getattr(s, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{prefix}.{name}", f"expected a number, got {value!r}")
    for name, ok, accepted in (
        ("weight_base", s.weight_base >= 1.0, ">= 1"),
        ("rcond", 0.0 < s.rcond < 1.0, "in (0, 1)"),
        ("reg", 0.0 < s.reg < 1.0, "in (0, 1)"),
        ("tolerance", s.tolerance > 0.0, "> 0"),
    ):
        if not ok:
            raise ParameterError(f"{prefix}.{name}", f"must be {accepted}")


@dataclass(frozen=True, eq=False)
class HQPSettings:
    """The shipped HQP stacks as a scenario's ``[planner.hqp]`` table describes them.

    :func:`~.planner.build_hqp_planner` turns them into the levels of task
    objects, the limit objects and the :class:`SolverSettings` (:attr:`solver`)
    of a :class:`~.planner.HierarchicalPlanner` (docs/model.md §8).

    Attributes
    ----------
    mode
        ``"strict"`` (a cascade of QPs, default) or ``"weighted"`` (one QP).
    backend
        QP backend by name (:func:`uvms_opt.qp.available_backends`); default daqp.
    native
        With ``backend="daqp"``, call daqp's own API on the built problem
        (:func:`uvms_opt.qp.daqp_native.solve_daqp`) instead of qpsolvers.
    shortcut
        Before calling the backend on a built QP, try its unconstrained
        minimizer ``−P^{-1}q``: if it satisfies every row it *is* the optimum
        (convexity), and the backend is only asked when a row binds.
    roll
        ``"fixed"`` (default: p removed from the variables) or ``"task"`` (p among
        them, with :class:`~uvms_opt.planning.tasks.RollTask` on top).
    secondary
        ``"task"`` (default: ``‖J_s ζ − v_s‖²``) or ``"closed_form"``
        (``‖ζ − J_s^+ v_s‖²_Q``, which reproduces (41) and (7)).
    v_max
        Velocity bounds (6+n,) [m/s, rad/s].
    joint_margin
        Margin m inside the joint limits [rad].
    joint_gain
        Velocity-damper gain γ ∈ (0, 1].
    actuator
        Whether actuator feasibility is a hard constraint.
    actuator_margin
        μ_a ∈ [0, 1): the fraction of each bound kept free (0.1: ±54 N, ±2.7 N·m).
    holding_headroom
        Where the holding force is already beyond a bound, the row is widened
        to it plus this fraction of the bound (reported as ``"<row> (holding)"``).
    effort_level
        Insert the one-step effort as a level at this position of the stack
        (0 = top; e.g. 1 just below the end-effector task), or None.
    effort_weight
        Weight of the one-step effort added to the regularization level (0: off).
    gradient_level, gradient_gain
        Insert the static-effort gradient task at this position (or None), with
        gain k_g [1/s].
    holding_level, holding_time
        Insert the holding task at this position (or None): the null-space
        motion that brings the holding force, payload included, toward its
        minimum in ``holding_time`` [s] (docs/model.md §8, *Energy*).
    holding_joint_weight
        Weight of the joint torques [1/m] against the thrusts in the holding
        task's rows (20 = 60 N / 3 N·m: each row relative to its bound).
    holding_damping
        λ of the holding level's damping rows ``λ σ₁(A) ζ = 0``, relative to
        its largest singular value (Levenberg–Marquardt).
    holding_anchor
        Weight, relative to σ₁(A), of the ψ and q1 rows of the coordination
        task (39) in the holding level (0: none): they keep the heading and
        the arm in the vehicle's plane, which the holding force barely sees.
    pitch_limit
        Hard bound |θ| ≤ pitch_limit [rad] by a velocity damper with
        ``joint_gain`` (None: none).
    weight_base
        Weighted mode: level k (0 = top) of L gets ``weight_base**(L − 1 − k)``.
    relax
        Relax infeasible hard constraints by slacks (else report ``"infeasible"``).
    rcond
        Relative singular-value cut of the level ranks.
    reg
        μ / s_1²: definiteness of a level's P on the directions it leaves free.
    tolerance
        Largest constraint violation accepted from a backend.
    """

    mode: str = "strict"
    backend: str = DEFAULT_BACKEND
    native: bool = True
    shortcut: bool = True
    roll: str = "fixed"
    secondary: str = "task"
    v_max: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_V_MAX))
    joint_margin: float = float(np.radians(5.0))
    joint_gain: float = 0.5
    actuator: bool = True
    actuator_margin: float = 0.1
    holding_headroom: float = 0.1
    effort_level: int | None = None
    effort_weight: float = 0.0
    gradient_level: int | None = None
    gradient_gain: float = 1.0
    holding_level: int | None = None
    holding_time: float = 5.0
    holding_joint_weight: float = 20.0
    holding_damping: float = 0.3
    holding_anchor: float = 1.0
    pitch_limit: float | None = None
    weight_base: float = 10.0
    relax: bool = True
    rcond: float = RCOND
    reg: float = 1e-6
    tolerance: float = 1e-6

    def __post_init__(self) -> None:
        for name, value, allowed in (
            ("mode", self.mode, MODES),
            ("roll", self.roll, ROLL_MODES),
            ("secondary", self.secondary, SECONDARY_FORMS),
        ):
            if value not in allowed:
                raise ParameterError(
                    f"hqp.{name}", f"expected one of {list(allowed)}, got {value!r}"
                )
        check_backend(self.backend)
        v = np.asarray(self.v_max, dtype=float)
        if v.ndim != 1 or not np.all(v > 0.0):
            raise ParameterError("hqp.v_max", "expected a vector of positive bounds")
        object.__setattr__(self, "v_max", v)
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                f.type in ("float", "float | None")
                and value is not None
                and (
                    isinstance(value, bool)
                    or not isinstance(value, (int, float))
                    or not np.isfinite(value)
                )
            ):
                raise ParameterError(f"hqp.{f.name}", f"expected a finite number, got {value!r}")
            if f.type == "bool" and not isinstance(value, bool):
                raise ParameterError(f"hqp.{f.name}", f"expected true or false, got {value!r}")
        checks = (
            ("joint_margin", self.joint_margin >= 0.0, ">= 0"),
            ("joint_gain", 0.0 < self.joint_gain <= 1.0, "in (0, 1]"),
            ("actuator_margin", 0.0 <= self.actuator_margin < 1.0, "in [0, 1)"),
            ("holding_headroom", 0.0 <= self.holding_headroom <= 1.0, "in [0, 1]"),
            ("effort_weight", self.effort_weight >= 0.0, ">= 0"),
            ("gradient_gain", self.gradient_gain >= 0.0, ">= 0"),
            ("holding_time", self.holding_time > 0.0, "> 0 [s]"),
            ("holding_joint_weight", self.holding_joint_weight > 0.0, "> 0"),
            ("holding_damping", self.holding_damping >= 0.0, ">= 0"),
            ("holding_anchor", self.holding_anchor >= 0.0, ">= 0"),
            (
                "pitch_limit",
                self.pitch_limit is None or 0.0 < self.pitch_limit < 1.5,
                "None or in (0, 1.5) [rad]",
            ),
            ("weight_base", self.weight_base >= 1.0, ">= 1"),
            ("rcond", 0.0 < self.rcond < 1.0, "in (0, 1)"),
            ("reg", 0.0 < self.reg < 1.0, "in (0, 1)"),
            ("tolerance", self.tolerance > 0.0, "> 0"),
        )
        for name, ok, accepted in checks:
            if not ok:
                raise ParameterError(f"hqp.{name}", f"must be {accepted}")
        for name, level in (("effort_level", self.effort_level),
                            ("gradient_level", self.gradient_level),
                            ("holding_level", self.holding_level)):  # fmt: skip
            if level is not None and (
                not isinstance(level, int) or isinstance(level, bool) or level < 0
            ):
                raise ParameterError(
                    f"hqp.{name}", f"must be an integer >= 0 or None, got {level!r}"
                )

    def replace(self, **changes: Any) -> HQPSettings:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    @property
    def solver(self) -> SolverSettings:
        """The solve's part of these settings (:class:`SolverSettings`)."""
        cached: SolverSettings | None = self.__dict__.get("_solver_cache")
        if cached is None:
            cached = SolverSettings(**{name: getattr(self, name) for name in _SOLVER_FIELDS})
            object.__setattr__(self, "_solver_cache", cached)
        return cached


def settings_from_table(d: Mapping[str, Any]) -> HQPSettings:
    """:class:`HQPSettings` from a scenario's ``[planner.hqp]`` table (missing keys: defaults).

    An unknown key or a value of the wrong kind is a
    :class:`~uvms_opt.exceptions.ParameterError` naming ``planner.hqp.<key>``.
    """
    names = {f.name for f in fields(HQPSettings)}
    for key in d:
        if key not in names:
            raise ParameterError(
                f"planner.hqp.{key}", f"unknown setting; expected one of {sorted(names)}"
            )
    try:
        return HQPSettings(**dict(d))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):  # named as the scenario file names it
            if exc.field.startswith("hqp."):
                raise type(exc)(f"planner.{exc.field}", exc.message) from None
            if exc.field in names:  # e.g. the backend's own check: "backend"
                raise type(exc)(f"planner.hqp.{exc.field}", exc.message) from None
            raise
        raise ParameterError("planner.hqp", str(exc)) from None


def closed_form_equivalent(**changes: Any) -> HQPSettings:
    """Settings whose strict plan equals the closed form's (docs/model.md §8).

    Strict mode, roll fixed, the coordination level as ``‖ζ − J_s^+ v_s‖²_Q``;
    with a symmetric metric Q = W and no active inequality the plan is (41)
    (c2), and (7) (c1) when Q is diagonal. ``changes`` override fields.
    """
    return HQPSettings(mode="strict", roll="fixed", secondary="closed_form").replace(**changes)


def hqp_metric(config: PlannerConfig | None = None) -> np.ndarray:
    """The SPD metric Q (6+n, 6+n) of the regularization for ``config``.

    The identity for ``pinv`` (6); else the diagonal of the motion-distribution
    matrix W as read by ``config.w_reading`` (the printed (40) is not symmetric
    and its symmetric part is indefinite, so it is no metric): the paper's 9×9
    one, or ``planner.motion_distribution`` for another arm
    (:meth:`~..config.PlannerConfig.motion_distribution_for`). Without a
    config: the diagonal of W (the reading ``"weight"``), the metric of the
    shipped c1 and c2 stacks, and the default of
    :class:`~uvms_opt.planning.tasks.RegularizationTask` and
    :class:`~uvms_opt.planning.tasks.ClosedFormCoordinationTask` built by
    :func:`~.planner.build_hqp_planner`.
    """
    if config is None:
        return default_metric()
    if config.variant == "pinv":
        return np.eye(config.n_dof)
    w = config.motion_distribution_for(config.n_dof)
    if WReading(config.w_reading) is WReading.INVERSE:
        w = np.linalg.inv(w)
    return np.diag(np.diag(w))
