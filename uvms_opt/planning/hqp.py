r"""The hierarchical QP planner (SPEC §11): the tasks of (7) as a lexicographic stack.

The decision variable is the velocity ζ held over the next period Δt. Each
level k is a least-squares task over the same task objects as the closed form
(:mod:`.tasks`),

.. math::

    \min_ζ \; \tfrac12 \lVert A_k ζ − b_k \rVert^2 ,

with ``A_k``, ``b_k`` already weighted (a weight matrix W_k = L_kᵀL_k enters
as ``A_k = L_k J_k``, ``b_k = L_k v_k``):

* ``roll`` (optional, highest) — see *Roll* below;
* ``end_effector`` — ``J ζ = ẋ_Ed − K_f e_E`` (the primary task);
* ``coordination`` — ``J_s ζ = η̇_sd − K_s e_s`` ((39)); or, in the
  closed-form-equivalent form, ``ζ = J_s^+ v_s`` in the metric Q (below);
* ``effort``, ``effort_gradient`` and ``holding`` (optional, off by default) —
  see *Energy*;
* ``regularization`` — ``‖ζ‖²_Q + ‖ζ‖²_{D^{1/2} Q D^{1/2}}`` with Q the SPD
  motion-distribution metric and ``D = α(t) K_ζ`` the self-motion damping of c1.

Every level keeps the **hard constraints** (all linear in ζ):

* joint limits in velocity-damper form, ``−γ (q − q_min − m) ≤ Δt q̇ ≤
  γ (q_max − m − q)`` (margin m, gain γ ∈ (0, 1]: with γ = 1 the next
  configuration ``q + Δt q̇`` lands at most on the margin);
* velocity bounds ``|ζ_i| ≤ v_max,i``;
* actuator feasibility: the generalized force of the step,
  ``τ(ζ) = M*(ζ − ζ_prev)/Δt + n*(ξ, ζ_prev) − δ̂``, mapped by B^+ within
  ``±(1 − μ_a)`` of the bounds (``δ̂`` the controller's disturbance estimate,
  zero offline). B^+ drops τ's roll component (not realizable);
* optionally (``pitch_limit``) ``|θ| ≤ θ_max`` in the same damper form on the
  pitch rate; from outside the limit only moving further out is forbidden.

If the hard constraints admit no ζ, they are relaxed by the smallest slacks
first — ``min ‖s‖²`` s.t. ``Cζ ≤ d + s`` — and the tasks are solved on the
relaxed set; every level then reports ``"relaxed"`` and the result names the
relaxed rows. Minimizing the slacks first is the limit of an infinitely heavy
slack weight: no weight to tune against the tasks' scales.

**Cascade (strict mode).** Level k is solved on the optimal set of the levels
above, parametrized as ``ζ = ζ*_{k−1} + Z_{k−1} z``: the optimal set of a
least-squares level on a convex set C is ``{ζ ∈ C : A_k ζ = A_k ζ*_k}`` (the
objective is strictly convex in ``A_k ζ``), so with the eigen-decomposition
``(A_k Z_{k−1})ᵀ(A_k Z_{k−1}) = V diag(s²) Vᵀ`` of rank r the next basis is
``Z_k = Z_{k−1} V_f`` (the columns of V beyond r). This is the null-space form
of "keep ``A_k ζ = A_k ζ*_k``", the inequalities kept as such: no equality rows
(dependent rows stall active-set solvers), each QP smaller than the last
(8 → 2 variables for the default stack), and a lower level cannot change a
higher level's residual by construction. Eigenvalues ``s² ≤ rcond · s_1²``
(rcond = 10⁻¹⁰, the closed form's cut on ``J W^{-1} Jᵀ``) count as zero. The
level QP has ``P = V diag(s_1², …, s_r², μ, …, μ) Vᵀ``, μ = 10⁻⁶ s_1²: the μ
terms hold the free directions at the velocity the step starts from (ζ_prev,
the stack's ``anchor``) so that P is definite; they change nothing unless an
inequality binds at the level (then one proximal re-solve, anchored at the
first answer, removes their bias). A level whose unconstrained optimum
``−P^{-1}q`` satisfies every row has it as its optimum (convexity): the backend
is only called where a row binds (``shortcut``, default on; the levels the
shortcut answers are built and answered in one compiled pass).

**Weighted mode.** One QP, ``Σ_k w_k ½‖A_k ζ − b_k‖²`` with
``w_k = base^{L−1−k}`` (level 0 the highest) under the same hard constraints.
It approaches the strict hierarchy only for weights far apart: the end-effector
task's smallest singular value (~0.01–0.05 along the plans) scales its weight by
its square, so base 10 (the default, weights 10^k) lets the planned
end-effector orientation drift by 2° on the line, base 10⁴ by 0.004°.

**Roll** (``roll``): ``"fixed"`` (default) removes the roll rate from the
variables (8 variables, ``p = 0``), as the closed form does; ``"task"`` keeps it
with the top level ``p = 0`` — in the strict cascade that level is always met
exactly unless the hard constraints forbid it, so it equals ``"fixed"`` at the
cost of one more QP (tested); it is what makes the roll soft in weighted mode.
Online, :meth:`HierarchicalPlanner.step` plans from the *estimated* roll, so the
eight actuated coordinates place the end-effector for the roll the vehicle has.

**Closed-form equivalence.** The comparative law (41),
``ζ = J_W^+ v_E + N J_s^+ v_s`` with ``N = I − J_W^+ J``, is *not* the
lexicographic solution of the coordination task (it projects the unconstrained
``J_s^+ v_s`` rather than minimizing ``‖J_s ζ − v_s‖`` in the null space). It is
exactly ``argmin_{J ζ = v_E} ‖ζ − J_s^+ v_s‖²_W`` for a symmetric positive
definite W (Lagrange: ``ζ = ζ_s − W^{-1}Jᵀλ``, J ζ = v_E), also where J loses
rank (J ζ = J J_W^+ v_E, its least-squares set). Adding ``½ζᵀ W D ζ`` gives c1's
``(I + N D) ζ = J_W^+ v_E + N J_s^+ v_s`` when W D is symmetric (W diagonal).
So ``secondary="closed_form"`` with metric Q = W reproduces c2 for any SPD W
and c1 for diagonal W; ``secondary="task"`` (default) is the true hierarchy.
The paper's W is not symmetric and its symmetric part is indefinite (eigenvalues
down to −0.06), so no QP metric equals it; the default metric is its diagonal
(:func:`hqp_metric`), which moves the closed-form plans by < 0.3° in attitude and
joints and < 0.1 % in ∫‖ζ‖² (docs/model.md §8).

**Energy** (SPEC §11, optional): ``effort_level`` inserts the predicted actuator
effort of the step, ``‖diag(1/F_max) B^+ τ(ζ)‖²`` — exact, since τ is affine in
ζ — as a level; ``effort_weight`` adds it to the regularization instead. The
one-step effort sees the configuration only through Δt and mostly penalizes
acceleration (``M*/Δt``), so ``gradient_level`` adds a gradient task on the
*static* holding effort ``c(ξ) = ‖diag(1/F_max) B^+ (g*(ξ) − δ̂)‖²``:
``ζ = −k_g J_ξ^{-T} ∇_ξ c`` (steepest descent of c in ζ, ∇ by forward
differences). A gradient task on the one-step effort itself would be a
linearization of what the effort term already minimizes exactly. In the
default strict stack nothing is left below the coordination task (8 = 6 + 2
variables), so these act in weighted mode or when placed above it.

That gradient treats δ̂ as a generalized force that does not move with the
configuration, so it cannot see that moving the vehicle relative to the
end-effector changes the payload's moments. ``holding_level`` adds the
*holding* task, which does: the payload is a force at the end-effector,
constant in NED, ``f_E = (J_{p,q}ᵀ)^+ δ̂_q`` from δ̂'s joint rows
(:meth:`HierarchicalPlanner.payload_force`), and the holding force of a
configuration is ``F_h(ξ) = B⁺(g*(ξ) − J_p(ξ)ᵀ f_E − δ̂_rest)`` with the rest of
δ̂ held. The level asks ``Ḟ_h = −F_h/T_h`` (a Gauss–Newton step toward the
least holding force, T_h = ``holding_time``): rows ``W_h ∂F_h/∂ξ J_ξ⁻¹ ζ =
−W_h F_h/T_h`` (W_h weighs joint torques ``holding_joint_weight`` times the
thrusts), Levenberg–Marquardt rows ``λ σ₁ ζ = 0`` (the least holding force is
not zero, so an undamped step runs to the velocity bounds), and the ψ, q1 rows
of (39) (``holding_anchor``), which keep the heading and the arm's swing the
holding force barely sees. With the level on, the actuator rows also carry
``∂F_h/∂ξ J_ξ⁻¹ ζ Δt``, so no step moves the *holding* force past a bound
(without it the plan slid into configurations whose holding torque was beyond
the joint-torque bound and then lost the path). ``pitch_limit`` bounds |θ|
with a velocity damper (the attitude range the sensors need).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from functools import cached_property, lru_cache
from typing import Any, NamedTuple

import numpy as np
import qpsolvers
from numba import njit

from ..exceptions import DimensionError, ParameterError
from ..model.kinematics import state_transform_inverse
from ..model.uvms import UVMSModel
from ..qp import DEFAULT_BACKEND, QPResult, check_backend, solve
from ..qp.daqp_native import solve_daqp
from .closed_form import RCOND, WReading, paper_motion_distribution
from .config import PlannerConfig
from .planner import VELOCITIES, KinematicPlanner, Plan, build_tasks
from .roll import StaticRoll
from .tasks import (
    Configuration,
    CoordinationTask,
    EndEffectorTask,
    SelfMotionTask,
)

__all__ = [
    "HQPPlan",
    "HQPResult",
    "HQPSettings",
    "HierarchicalPlanner",
    "LevelProblem",
    "LevelResult",
    "TaskStack",
    "build_hqp_planner",
    "build_level",
    "build_relaxation",
    "build_weighted",
    "closed_form_equivalent",
    "hqp_metric",
    "settings_from_table",
    "solve_stack",
]

MODES = ("strict", "weighted")
ROLL_MODES = ("fixed", "task")
SECONDARY_FORMS = ("task", "closed_form")

_DEFAULT_V_MAX = (1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0)  # [m/s, rad/s]
_STATUS_ORDER = ("optimal", "relaxed", "infeasible", "failed")
_FEAS_TOL = 1e-9  # added to h_z below the top level [constraint units]
_SLACK_TOL = 1e-9  # slacks below this are not a relaxation
# A relaxed row gets s(1 + m) + m, m = 1e-4: a minimal relaxation leaves a set of measure
# zero (one point where rows conflict) that backends report infeasible; this gives it an
# interior of 1e-4 (m/s, rad/s, or a 1e-4 fraction of a bound).
_RELAX_MARGIN = 1e-4
_SHORTCUT = "unconstrained"  # QPResult.backend when the shortcut answered
_EMPTY = np.zeros(0)
_NO_ROWS = np.zeros((0, 0))
_GRADIENT_STEP = 1e-6  # forward-difference step in ξ of the energy tasks [m, rad]
_LATERAL_ROWS = (2, 3)  # ψ and q1 among η_s = [φ, θ, ψ, q1, q2] of (39)


# ----------------------------------------------------------------------------- settings
@dataclass(frozen=True, eq=False)
class HQPSettings:
    """How the hierarchical planner builds and solves its QPs.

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
        ``"fixed"`` (default) or ``"task"`` (module docstring).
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
        minimum in ``holding_time`` [s] (module docstring, *Energy*).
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
    v_max: np.ndarray = field(default_factory=lambda: np.array(_DEFAULT_V_MAX))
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
                and (isinstance(value, bool) or not isinstance(value, (int, float)))
            ):
                raise ParameterError(f"hqp.{f.name}", f"expected a number, got {value!r}")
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
                raise ParameterError(f"planner.{exc.field}", exc.message) from None
            raise
        raise ParameterError("planner.hqp", str(exc)) from None


def closed_form_equivalent(**changes: Any) -> HQPSettings:
    """Settings whose strict plan equals the closed form's (module docstring).

    Strict mode, roll fixed, the coordination level as ``‖ζ − J_s^+ v_s‖²_Q``;
    with a symmetric metric Q = W and no active inequality the plan is (41)
    (c2), and (7) (c1) when Q is diagonal. ``changes`` override fields.
    """
    return HQPSettings(mode="strict", roll="fixed", secondary="closed_form").replace(**changes)


def hqp_metric(config: PlannerConfig) -> np.ndarray:
    """The SPD metric Q (9, 9) of the regularization for ``config``.

    The identity for ``pinv`` (6); else the diagonal of the motion-distribution
    matrix W as read by ``config.w_reading`` (the printed (40) is not symmetric
    and its symmetric part is indefinite, so it is no metric).
    """
    if config.variant == "pinv":
        return np.eye(9)
    w = paper_motion_distribution()
    if WReading(config.w_reading) is WReading.INVERSE:
        w = np.linalg.inv(w)
    return np.diag(np.diag(w))


# ----------------------------------------------------------------------------- stacks
class Level(NamedTuple):
    """One least-squares level ``½‖A ζ − b‖²`` (already weighted)."""

    name: str
    A: np.ndarray  # (k, n)
    b: np.ndarray  # (k,)


class TaskStack(NamedTuple):
    """The levels and hard constraints of one planning step, over n variables.

    Attributes
    ----------
    levels
        Highest priority first.
    lb, ub
        Box bounds of the variables (n,) (velocity bounds and joint dampers).
    G, h
        Actuator rows ``G ζ ≤ h`` (m, n), (m,), normalized by the bounds (m may be 0).
    coordinates
        Which coordinates of ζ (6+n_joints) the variables are, (n,).
    size
        6 + n_joints.
    box_labels, row_labels
        Names of the variables (n,) and of the rows of G (m,), for reports.
    anchor
        Where a level holds the directions it leaves free (n,): the velocity
        the step starts from (zero if None); it only matters where an
        inequality is active before the levels below fix those directions.
    """

    levels: tuple[Level, ...]
    lb: np.ndarray
    ub: np.ndarray
    G: np.ndarray
    h: np.ndarray
    coordinates: np.ndarray
    size: int
    box_labels: tuple[str, ...] = ()
    row_labels: tuple[str, ...] = ()
    anchor: np.ndarray | None = None

    @property
    def identity(self) -> np.ndarray:
        """I (n, n), the top level's basis."""
        return _identity(self.n)

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.coordinates.shape[0])

    def expand(self, x: np.ndarray) -> np.ndarray:
        """ζ (size,) from the variables x (n,), zero elsewhere."""
        zeta = np.zeros(self.size)
        zeta[self.coordinates] = x
        return zeta


@lru_cache(maxsize=8)
def _identity(n: int) -> np.ndarray:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


class LevelProblem(qpsolvers.Problem):
    """The QP of one strict level in the reduced variable z: ``ζ = origin + basis z``.

    A :class:`qpsolvers.Problem` (solve it with any backend) that also carries
    the map back to ζ and the basis left to the next level.

    Attributes
    ----------
    origin
        ζ*_{k−1}, the optimum of the levels above (n,).
    basis
        Z_{k−1} (n, d), orthonormal columns.
    next_basis
        Z_k (n, d − rank): the directions this level leaves free.
    rank
        Number of directions this level fixes.
    unconstrained
        The unconstrained minimizer ``−P^{-1}q`` if it satisfies every row
        (then it is the optimum), else None.
    """

    def __init__(
        self,
        P: np.ndarray,
        q: np.ndarray,
        G: np.ndarray | None,
        h: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        origin: np.ndarray,
        basis: np.ndarray,
        next_basis: np.ndarray,
        rank: int,
        unconstrained: np.ndarray | None = None,
    ) -> None:
        super().__init__(P, q, G, h, None, None, lb, ub)
        self.origin = origin
        self.basis = basis
        self.next_basis = next_basis
        self.rank = rank
        self.unconstrained = unconstrained

    def zeta(self, z: np.ndarray) -> np.ndarray:
        """The variables ``origin + basis z`` (n,)."""
        return self.origin + self.basis @ z


@njit(cache=True)
def _level_qp(
    A: np.ndarray,
    b: np.ndarray,
    origin: np.ndarray,
    basis: np.ndarray,
    anchor: np.ndarray,
    top: bool,
    rcond: float,
    reg: float,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Level ``½‖A(o + Z z) − b‖²`` as a QP in z, with its constraints and shortcut.

    From the eigen-decomposition ``(AZ)ᵀ(AZ) = V diag(s²) Vᵀ``: directions
    with ``s² ≤ rcond · s_1²`` are left free, held near ``anchor`` by
    ``½ μ ‖V_fᵀ(z − z_a)‖²`` (``μ = reg · s_1²``, ``z_a = Zᵀ(anchor − o)``)
    so that P is definite; the objective is projected off them.

    Returns P (d, d), q (d,), the next basis Z V_f (n, d − r), the rank r,
    the rows ``G_z z ≤ h_z`` of every hard constraint on ``o + Z z`` (empty for
    the top level, whose box and rows apply to z = ζ directly; non-finite rows
    dropped; h_z + _FEAS_TOL), the unconstrained minimizer ``−P^{-1} q`` and
    whether it satisfies every row.
    """
    az = A.copy() if top else np.ascontiguousarray(A @ basis)
    r = b - A @ origin
    d = az.shape[1]
    lam, v = np.linalg.eigh(az.T @ az)  # ascending
    lam = lam[::-1].copy()
    v = np.ascontiguousarray(v[:, ::-1])
    rank = 0
    if d > 0 and lam[0] > 0.0:
        cut = rcond * lam[0]
        for i in range(d):
            if lam[i] > cut:
                rank += 1
    mu = reg * (lam[0] if rank > 0 else 1.0)
    ev = np.full(d, mu)
    ev[:rank] = lam[:rank]
    P = (v * ev) @ v.T
    P = 0.5 * (P + P.T)
    vr = np.ascontiguousarray(v[:, :rank])
    vf = np.ascontiguousarray(v[:, rank:])
    z_a = (anchor - origin) if top else np.ascontiguousarray(basis.T) @ (anchor - origin)
    q = -(vr @ (vr.T @ (az.T @ r))) - mu * (vf @ (vf.T @ z_a))
    nxt = vf.copy() if top else basis @ vf
    x = -(v @ ((v.T @ q) / ev))
    feasible = True
    if top:
        for i in range(d):
            if x[i] < lb[i] or x[i] > ub[i]:
                feasible = False
        for i in range(G.shape[0]):
            if G[i] @ x > h[i]:
                feasible = False
        return P, q, nxt, rank, np.zeros((0, d)), np.zeros(0), x, feasible
    n = basis.shape[0]
    m = G.shape[0]
    gz = np.empty((2 * n + m, d))
    hz = np.empty(2 * n + m)
    k = 0
    for i in range(n):
        if np.isfinite(ub[i]):
            gz[k] = basis[i]
            hz[k] = ub[i] - origin[i] + _FEAS_TOL
            k += 1
        if np.isfinite(lb[i]):
            gz[k] = -basis[i]
            hz[k] = origin[i] - lb[i] + _FEAS_TOL
            k += 1
    if m > 0:
        gb = G @ basis
        go = G @ origin
        for i in range(m):
            gz[k] = gb[i]
            hz[k] = h[i] - go[i] + _FEAS_TOL
            k += 1
    gz = gz[:k].copy()
    hz = hz[:k].copy()
    for i in range(k):
        if gz[i] @ x > hz[i]:
            feasible = False
    return P, q, nxt, rank, gz, hz, x, feasible


def build_level(
    stack: TaskStack,
    k: int,
    origin: np.ndarray | None = None,
    basis: np.ndarray | None = None,
    rcond: float = RCOND,
    reg: float = 1e-6,
    anchor: np.ndarray | None = None,
) -> LevelProblem:
    """The QP of strict level ``k`` on the optimal set ``origin + span(basis)`` of those above.

    Parameters
    ----------
    stack
        The step's levels and hard constraints.
    k
        Level index (0 = top).
    origin, basis
        ζ*_{k−1} (n,) and Z_{k−1} (n, d); None for the top level (0 and I).
    rcond, reg
        Rank cut and definiteness (:class:`HQPSettings`).
    anchor
        Where the level holds the directions it leaves free (n,); default
        ``stack.anchor`` (then zero).

    Returns
    -------
    LevelProblem
        ``min ½ zᵀPz + qᵀz`` s.t. the hard constraints on ``origin + basis z``
        (box bounds when the basis is the identity).
    """
    level = stack.levels[k]
    n = stack.n
    top = basis is None
    if top and origin is not None:
        raise ParameterError("origin", "the top level (basis None) starts from ζ = 0")
    o = np.zeros(n) if origin is None else origin
    z = stack.identity if basis is None else basis
    if anchor is None:
        anchor = stack.anchor if stack.anchor is not None else np.zeros(n)
    # Below the top level the optimum above lies on its active rows up to rounding
    # (h_z ≈ −1e-16 there): _FEAS_TOL keeps z = 0 feasible for backends that check strictly.
    P, q, nxt, rank, gz, hz, x, feasible = _level_qp(
        level.A, level.b, o, z, anchor, top, rcond, reg, stack.lb, stack.ub, stack.G, stack.h
    )
    shortcut = x if feasible else None
    if top:
        has_rows = stack.G.shape[0] > 0
        return LevelProblem(P, q, stack.G if has_rows else None, stack.h if has_rows else None,
                            stack.lb, stack.ub, o, z, nxt, rank, shortcut)  # fmt: skip
    if hz.shape[0] == 0:
        return LevelProblem(P, q, None, None, None, None, o, z, nxt, rank, shortcut)
    return LevelProblem(P, q, gz, hz, None, None, o, z, nxt, rank, shortcut)


def level_weights(n_levels: int, base: float) -> np.ndarray:
    """Weighted mode: ``base**(L − 1 − k)`` for k = 0 (top) … L − 1."""
    return base ** np.arange(n_levels - 1, -1, -1, dtype=float)


def build_weighted(stack: TaskStack, weight_base: float = 10.0) -> qpsolvers.Problem:
    """The weighted-mode QP: ``min Σ_k w_k ½‖A_k ζ − b_k‖²`` s.t. the hard constraints."""
    w = level_weights(len(stack.levels), weight_base)
    P = np.zeros((stack.n, stack.n))
    q = np.zeros(stack.n)
    for wk, level in zip(w, stack.levels, strict=True):
        P += wk * (level.A.T @ level.A)
        q -= wk * (level.A.T @ level.b)
    P = 0.5 * (P + P.T)
    has_g = stack.G.shape[0] > 0
    return qpsolvers.Problem(
        P, q, stack.G if has_g else None, stack.h if has_g else None, None, None, stack.lb, stack.ub
    )


def _constraint_rows(stack: TaskStack) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Every hard constraint as ``C ζ ≤ d`` (finite rows only) with its label."""
    n = stack.n
    names = stack.box_labels or tuple(f"x{i}" for i in range(n))
    rows, rhs, labels = [], [], []
    for i in range(n):
        if np.isfinite(stack.ub[i]):
            rows.append(np.eye(n)[i])
            rhs.append(stack.ub[i])
            labels.append(f"{names[i]} upper")
        if np.isfinite(stack.lb[i]):
            rows.append(-np.eye(n)[i])
            rhs.append(-stack.lb[i])
            labels.append(f"{names[i]} lower")
    row_names = stack.row_labels or tuple(f"g{i}" for i in range(stack.G.shape[0]))
    for i in range(stack.G.shape[0]):
        rows.append(stack.G[i])
        rhs.append(stack.h[i])
        labels.append(row_names[i])
    return np.array(rows).reshape(-1, n), np.array(rhs), labels


def build_relaxation(stack: TaskStack, eps: float = 1e-8) -> qpsolvers.Problem:
    r"""The smallest relaxation of the hard constraints, a QP in ``[ζ; s]``.

    .. math::

        \min_{ζ, s} \tfrac12 \lVert s \rVert^2 + \tfrac{ε}{2} \lVert ζ \rVert^2
        \quad \text{s.t.} \quad C ζ − s ≤ d, \; s ≥ 0,

    with every hard constraint a row of ``C ζ ≤ d`` (box rows in m/s or rad/s,
    actuator rows as fractions of the bounds).
    """
    C, d, _ = _constraint_rows(stack)
    n, m = stack.n, C.shape[0]
    P = np.diag(np.concatenate([np.full(n, eps), np.ones(m)]))
    G = np.hstack([C, -np.eye(m)])
    lb = np.concatenate([np.full(n, -np.inf), np.zeros(m)])
    return qpsolvers.Problem(P, np.zeros(n + m), G, d, None, None, lb, None)


def _relaxed(stack: TaskStack, settings: HQPSettings) -> tuple[TaskStack, float, tuple[str, ...]]:
    """The stack with its hard constraints minimally relaxed, the largest slack, the relaxed rows.

    The slacks are those of the relaxation QP's ζ, ``s = max(0, C ζ − d)``, so the
    relaxed set contains that ζ whatever the backend's accuracy; should the
    relaxation QP itself fail, ζ = 0 clipped to the box is used (larger slacks,
    still a feasible relaxed set).
    """
    n = stack.n
    res = _solve(build_relaxation(stack), settings)
    if res.x is not None and np.all(np.isfinite(res.x)):
        x = res.x[:n]
    else:
        x = np.clip(np.zeros(n), np.minimum(stack.lb, stack.ub), stack.ub)
    C, d, labels = _constraint_rows(stack)
    s = np.maximum(C @ x - d, 0.0)
    s = np.where(s > _SLACK_TOL, s + _RELAX_MARGIN + _RELAX_MARGIN * s, 0.0)
    lb, ub, h = stack.lb.copy(), stack.ub.copy(), stack.h.copy()
    k = 0
    for i in range(n):
        if np.isfinite(stack.ub[i]):
            ub[i] += s[k]
            k += 1
        if np.isfinite(stack.lb[i]):
            lb[i] -= s[k]
            k += 1
    h += s[k:]
    relaxed = tuple(label for label, si in zip(labels, s, strict=True) if si > 0.0)
    return stack._replace(lb=lb, ub=ub, h=h), float(s.max(initial=0.0)), relaxed


# ----------------------------------------------------------------------------- results
class LevelResult(NamedTuple):
    """The outcome of one level of one step.

    Attributes
    ----------
    name
        The level's name.
    status
        ``"optimal"``, ``"relaxed"`` (solved on relaxed hard constraints),
        ``"infeasible"`` or ``"failed: <reason>"``.
    residual
        ``‖A ζ − b‖`` at the step's ζ, in the level's weighted units (m/s,
        rad/s for the tasks; fractions of the bounds for the effort).
    rank
        Directions this level fixed (0 when the levels above left none).
    dof
        Free directions it was given.
    solve_time
        Backend time of its QP [s] (0 when no QP was needed).
    """

    name: str
    status: str
    residual: float
    rank: int
    dof: int
    solve_time: float


class _Outcome(NamedTuple):
    """What a solve leaves for the lazily computed parts of :class:`HQPResult`."""

    stack: TaskStack
    x: np.ndarray
    statuses: tuple[str, ...]
    ranks: tuple[int, ...]
    dofs: tuple[int, ...]
    times: tuple[float, ...]


@dataclass(frozen=True, eq=False)
class HQPResult:
    """The outcome of one hierarchical planning step.

    Attributes
    ----------
    zeta
        The planned velocity ζ_d (6+n,) [m/s, rad/s] (zero on fixed coordinates).
    status
        The worst level status.
    relaxation
        Largest slack of the hard constraints (0 if none was needed).
    relaxed
        Names of the relaxed constraint rows.
    solve_time
        Sum of the backends' times [s] (0 for a level the shortcut answered).
    wall_time
        Building the levels' QPs and solving them [s].
    levels
        Per level, highest priority first (:class:`LevelResult`, computed on
        first access, as ``n_active``).
    n_active
        Hard-constraint rows active at ζ (within 1e-7 of their bound).
    """

    zeta: np.ndarray
    status: str
    relaxation: float
    relaxed: tuple[str, ...]
    solve_time: float
    wall_time: float
    outcome: _Outcome = field(repr=False)

    @cached_property
    def levels(self) -> tuple[LevelResult, ...]:
        """Status, residual, rank, free directions and backend time of each level."""
        o = self.outcome
        return tuple(
            LevelResult(lv.name, st, _residual(lv.A, lv.b, o.x), r, d, tm)
            for lv, st, r, d, tm in zip(o.stack.levels, o.statuses, o.ranks, o.dofs, o.times,
                                        strict=True)
        )  # fmt: skip

    @cached_property
    def n_active(self) -> int:
        """Hard-constraint rows within 1e-7 of their bound at ζ."""
        st = self.outcome.stack
        return int(_n_active(self.outcome.x, st.lb, st.ub, st.G, st.h, 1e-7))

    @property
    def ok(self) -> bool:
        """True if every level is optimal or relaxed."""
        return self.status in ("optimal", "relaxed")

    def residual(self, name: str) -> float:
        """The residual of the level ``name``."""
        for level in self.levels:
            if level.name == name:
                return level.residual
        names = [lv.name for lv in self.levels]
        raise ParameterError("level", f"no level {name!r}; levels: {names}")


def _worst(statuses: Sequence[str]) -> str:
    return max(statuses, key=lambda s: _STATUS_ORDER.index(s.split(":")[0]))


# proxsuite 0.8 reports the degenerate lower levels (rows active above) primal infeasible
# (../shared/QP_BACKENDS.md); solving the closest feasible problem returns the optimum, and
# a point that violates the constraints is still caught by uvms_opt.qp.solve's check.
_BACKEND_OPTIONS: dict[str, dict[str, Any]] = {"proxqp": {"primal_infeasibility_solving": True}}


@njit(cache=True)
def _unconstrained(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """``x = −P^{-1} q`` and whether it satisfies ``G x ≤ h`` and ``lb ≤ x ≤ ub``."""
    x = np.linalg.solve(P, -q)
    for i in range(lb.shape[0]):
        if x[i] < lb[i] or x[i] > ub[i]:
            return x, False
    for i in range(G.shape[0]):
        if G[i] @ x > h[i]:
            return x, False
    return x, True


def _solve(problem: qpsolvers.Problem, settings: HQPSettings) -> QPResult:
    if settings.shortcut:
        # A convex QP whose unconstrained minimizer satisfies every row has it as its optimum.
        if isinstance(problem, LevelProblem):
            if problem.unconstrained is not None:
                return QPResult(problem.unconstrained, "optimal", _SHORTCUT, 0.0)
            return _backend(problem, settings)
        t0 = time.perf_counter()
        G = problem.G if problem.G is not None else _NO_ROWS.reshape(0, problem.q.shape[0])
        x, feasible = _unconstrained(
            problem.P, problem.q, G,
            problem.h if problem.h is not None else _EMPTY,
            problem.lb if problem.lb is not None else _EMPTY,
            problem.ub if problem.ub is not None else _EMPTY,
        )  # fmt: skip
        if feasible:
            return QPResult(x, "optimal", _SHORTCUT, time.perf_counter() - t0)
    return _backend(problem, settings)


def _backend(problem: qpsolvers.Problem, settings: HQPSettings) -> QPResult:
    if settings.backend == "daqp" and settings.native:
        return solve_daqp(problem, settings.tolerance)
    return solve(problem, settings.backend, tolerance=settings.tolerance,
                 options=_BACKEND_OPTIONS.get(settings.backend))  # fmt: skip


def _touches(problem: qpsolvers.Problem, x: np.ndarray) -> bool:
    """True if ``x`` lies on a constraint of ``problem`` (within 1e-9)."""
    G = problem.G if problem.G is not None else _NO_ROWS
    h = problem.h if problem.h is not None else _EMPTY
    lb = problem.lb if problem.lb is not None else _EMPTY
    ub = problem.ub if problem.ub is not None else _EMPTY
    return bool(_n_active(x, lb, ub, G.reshape(-1, x.shape[0]) if G.size == 0 else G, h, 1e-9))


def _residual(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """‖A x − b‖."""
    r = A @ x - b
    return math.sqrt(float(r @ r))


@njit(cache=True)
def _n_active(
    x: np.ndarray, lb: np.ndarray, ub: np.ndarray, G: np.ndarray, h: np.ndarray, tol: float
) -> int:
    """Rows of ``lb ≤ x ≤ ub`` (if given) and ``G x ≤ h`` within ``tol`` of their bound."""
    k = 0
    for i in range(min(x.shape[0], lb.shape[0])):
        if x[i] >= ub[i] - tol or x[i] <= lb[i] + tol:
            k += 1
    for i in range(G.shape[0]):
        if G[i] @ x >= h[i] - tol:
            k += 1
    return k


def solve_stack(
    stack: TaskStack, settings: HQPSettings | None = None, fallback: np.ndarray | None = None
) -> HQPResult:
    """Solve a :class:`TaskStack` in the settings' mode; failures are reported, not raised.

    Parameters
    ----------
    stack
        The step's levels and hard constraints.
    settings
        Mode, backend, tolerances (default :class:`HQPSettings`).
    fallback
        Variables (n,) returned when no level could be solved (default: zero).
    """
    s = settings if settings is not None else HQPSettings()
    state = _Relaxation(stack, s)
    # Contradictory bounds: no backend is asked before relaxing.
    if (stack.lb > stack.ub).any() and not state.relax():
        L = len(stack.levels)
        return _report(stack, fallback, [state.failure] * L, [0] * L, [0] * L, [0.0] * L,
                       state, 0.0, solved=False)  # fmt: skip
    if s.mode == "weighted":
        return _solve_weighted(state, fallback)
    return _solve_strict(state, fallback)


@njit(cache=True)
def _cascade(
    A_all: np.ndarray,
    b_all: np.ndarray,
    rows: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    anchor: np.ndarray,
    rcond: float,
    reg: float,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The strict cascade as far as every level's unconstrained optimum is feasible.

    The levels' ``A``, ``b`` stacked (``rows`` each); each level exactly as
    :func:`build_level` builds it (:func:`_level_qp`). Returns the first level
    whose QP needs a backend (L if none), the optimum ``origin`` and ``basis``
    reached before it, and the ranks and free directions (dofs) of the levels.
    """
    n = lb.shape[0]
    L = rows.shape[0]
    ranks = np.zeros(L, dtype=np.int64)
    dofs = np.zeros(L, dtype=np.int64)
    origin = np.zeros(n)
    basis = np.eye(n)
    start = 0
    for k in range(L):
        stop = start + rows[k]
        d = basis.shape[1]
        dofs[k] = d
        if d > 0:
            A = np.ascontiguousarray(A_all[start:stop])
            _, _, nxt, rank, _, _, x, feasible = _level_qp(
                A, b_all[start:stop], origin, basis, anchor, k == 0, rcond, reg, lb, ub, G, h
            )
            if not feasible:
                return k, origin, basis, ranks, dofs
            origin = origin + basis @ x
            basis = nxt
            ranks[k] = rank
        start = stop
    return L, origin, basis, ranks, dofs


class _Relaxation:
    """The hard constraints in use for a step: as given, or minimally relaxed once."""

    def __init__(self, stack: TaskStack, settings: HQPSettings) -> None:
        self.t0 = time.perf_counter()
        self.stack = stack
        self.settings = settings
        self.work = stack
        self.tried = False
        self.relaxed = False
        self.slack = 0.0
        self.rows: tuple[str, ...] = ()
        self.failure = "infeasible"

    def relax(self) -> bool:
        """Relax once (if allowed); True if ``work`` changed to a relaxed, feasible set."""
        if self.tried:
            return False
        self.tried = True
        if not self.settings.relax:
            return False
        self.work, self.slack, self.rows = _relaxed(self.stack, self.settings)
        self.relaxed = True
        return True

    @property
    def ok_status(self) -> str:
        return "relaxed" if self.relaxed else "optimal"


def _solve_weighted(state: _Relaxation, fallback: np.ndarray | None) -> HQPResult:
    s = state.settings
    L = len(state.stack.levels)
    res = _solve(build_weighted(state.work, s.weight_base), s)
    solve_time = res.solve_time
    if not res.found and state.relax():
        res = _solve(build_weighted(state.work, s.weight_base), s)
        solve_time += res.solve_time
    found = res.found and res.x is not None
    status = state.ok_status if found else res.status
    x = res.x if found else fallback
    return _report(state.work, x, [status] * L, [state.stack.n] + [0] * (L - 1),
                   [state.stack.n] * L, [solve_time] + [0.0] * (L - 1), state, solve_time,
                   solved=found)  # fmt: skip


def _solve_strict(state: _Relaxation, fallback: np.ndarray | None) -> HQPResult:
    s = state.settings
    stack = state.stack
    L = len(stack.levels)
    statuses = [state.ok_status] * L
    ranks = [0] * L
    dofs = [0] * L
    times = [0.0] * L
    origin: np.ndarray | None = None
    basis: np.ndarray | None = None
    solved = False
    first = 0
    if s.shortcut and not state.relaxed:
        # Every level built and answered by its unconstrained optimum, in one kernel,
        # as long as that optimum is feasible; the backend takes over from there.
        levels = stack.levels
        first, o, z, r, d = _cascade(
            np.concatenate([lv.A for lv in levels]), np.concatenate([lv.b for lv in levels]),
            np.array([lv.A.shape[0] for lv in levels]), stack.lb, stack.ub, stack.G, stack.h,
            stack.anchor if stack.anchor is not None else np.zeros(stack.n), s.rcond, s.reg,
        )  # fmt: skip
        ranks[:first] = r[:first].tolist()
        dofs[:first] = d[:first].tolist()
        if first == L:
            return _report(stack, o, statuses, ranks, dofs, times, state, 0.0, solved=True)
        if first > 0:
            origin, basis, solved = o, z, True
    for k in range(first, L):
        dof = stack.n if basis is None else basis.shape[1]
        dofs[k] = dof
        if dof == 0:  # fixed by the levels above: nothing to solve
            statuses[k] = state.ok_status
            continue
        problem = build_level(state.work, k, origin, basis, s.rcond, s.reg)
        res = _solve(problem, s)
        spent = res.solve_time
        if not res.found and not solved and state.relax():
            problem = build_level(state.work, k, origin, basis, s.rcond, s.reg)
            res = _solve(problem, s)
            spent += res.solve_time
        if (res.found and res.x is not None and res.backend != _SHORTCUT
                and problem.rank < dof and _touches(problem, res.x)):  # fmt: skip
            # An active row couples the level's objective with the directions it leaves
            # free, so μ biases the optimum: one proximal step (anchor there) removes it.
            polished = build_level(state.work, k, origin, basis, s.rcond, s.reg,
                                   anchor=problem.zeta(res.x))  # fmt: skip
            again = _solve(polished, s)
            spent += again.solve_time
            if again.found and again.x is not None:
                problem, res = polished, again
        times[k] = spent
        if res.found and res.x is not None:
            origin = problem.zeta(res.x)
            basis = problem.next_basis
            solved = True
            statuses[k] = state.ok_status
            ranks[k] = problem.rank
        else:  # reported; the levels below keep this level's freedom
            statuses[k] = res.status
    return _report(state.work, origin if solved else fallback, statuses, ranks, dofs,
                   times, state, sum(times), solved=solved)  # fmt: skip


def _report(
    stack: TaskStack,
    x: np.ndarray | None,
    statuses: Sequence[str],
    ranks: Sequence[int],
    dofs: Sequence[int],
    times: Sequence[float],
    state: _Relaxation,
    solve_time: float,
    solved: bool,
) -> HQPResult:
    if x is None:
        x = np.zeros(stack.n)
    if not solved:  # a fallback: keep it inside the box at least
        x = np.clip(x, np.minimum(stack.lb, stack.ub), stack.ub)
    first = statuses[0]
    uniform = all(st == first for st in statuses)
    return HQPResult(
        zeta=stack.expand(x),
        status=first if uniform else _worst(statuses),
        relaxation=state.slack,
        relaxed=state.rows,
        solve_time=solve_time,
        wall_time=time.perf_counter() - state.t0,
        outcome=_Outcome(stack, x, tuple(statuses), tuple(ranks), tuple(dofs), tuple(times)),
    )


# ----------------------------------------------------------------------------- constraints
@njit(cache=True)
def _hard_constraints(
    index: np.ndarray,
    v_max: np.ndarray,
    q: np.ndarray,
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    margin: float,
    gain: float,
    dt: float,
    M: np.ndarray,
    bias: np.ndarray,
    zeta_prev: np.ndarray,
    delta: np.ndarray,
    b_scaled: np.ndarray,
    f_lower: np.ndarray,
    f_upper: np.ndarray,
    headroom: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The hard constraints on the variables ``index``: box and actuator rows.

    Returns ``lb, ub`` (n,) — velocity bounds, tightened on the joints by the
    dampers ``−γ(q − q_min − m)/Δt ≤ q̇ ≤ γ(q_max − m − q)/Δt`` — and the
    allocation of ``τ(ζ) = M(ζ − ζ_prev)/Δt + n − δ̂`` scaled by the bounds,
    ``F/F_s = E x + e`` (m, n), (m,), with its rows ``[E; −E] x ≤ h`` (2m, n).
    An empty M (0, 0) gives no actuator rows.

    A row whose *holding* force ``B⁺(n − δ̂)`` (the force at ζ = ζ_prev) is
    already beyond its bound is widened to that force plus ``headroom`` (a
    fraction of the bound): the plan may not make it much worse, but it is not
    asked to bring it back by accelerating either — the minimal-slack
    relaxation would otherwise trade the path for thrust that no motion can give
    (with tightened bounds the plan let the vehicle sink to unload the heave
    thrusters and left the path) — and it keeps room to accelerate along the
    path (without it the tight scenario's plan, pinned at joint 2's holding
    torque, fell behind: IAE_pos 2.67 against 1.32 with 0.1).
    """
    n = index.shape[0]
    lb = np.empty(n)
    ub = np.empty(n)
    for i in range(n):
        c = index[i]
        lb[i] = -v_max[c]
        ub[i] = v_max[c]
        if c >= 6:
            j = c - 6
            ub[i] = min(ub[i], gain * (q_upper[j] - margin - q[j]) / dt)
            lb[i] = max(lb[i], -gain * (q[j] - q_lower[j] - margin) / dt)
    if M.shape[0] == 0:
        return lb, ub, np.zeros((0, n)), np.zeros(0), np.zeros((0, n)), np.zeros(0)
    c_vec = bias - delta - M @ zeta_prev / dt
    m_sel = np.empty((M.shape[0], n))
    for i in range(n):
        m_sel[:, i] = M[:, index[i]] / dt
    E = b_scaled @ m_sel
    e = b_scaled @ c_vec
    m = E.shape[0]
    hold = b_scaled @ (bias - delta)
    upper = np.where(hold > f_upper, hold + headroom, f_upper)
    lower = np.where(hold < f_lower, hold - headroom, f_lower)
    G = np.empty((2 * m, n))
    h = np.empty(2 * m)
    G[:m] = E
    G[m:] = -E
    h[:m] = upper - e
    h[m:] = e - lower
    return lb, ub, E, e, G, h


def _forward_jacobian(
    fun: Callable[[np.ndarray], np.ndarray], xi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(f(ξ) (k,), ∂f/∂ξ (k, 6+n)) by forward differences of step ``_GRADIENT_STEP``."""
    f0 = fun(xi)
    d = np.empty((f0.shape[0], xi.shape[0]))
    for j in range(xi.shape[0]):
        x = xi.copy()
        x[j] += _GRADIENT_STEP
        d[:, j] = (fun(x) - f0) / _GRADIENT_STEP
    return f0, d


# ----------------------------------------------------------------------------- planner
@dataclass(frozen=True, eq=False)
class HQPPlan(Plan):
    """A :class:`~.planner.Plan` of the hierarchical planner, with per-step outcomes.

    Attributes
    ----------
    statuses
        Per-step status (N,) (``"optimal"``, ``"relaxed"``, ``"infeasible"``, ``"failed: …"``).
    level_names
        Names of the levels, highest first.
    residuals
        Per-step level residuals (N, L).
    relaxation
        Largest slack of the hard constraints per step (N,).
    solve_time
        Backend time per step (N,) [s].
    """

    statuses: np.ndarray = field(default_factory=lambda: np.array([], dtype=object))
    level_names: tuple[str, ...] = ()
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    relaxation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_time: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def summary(self) -> dict[str, Any]:
        """Scalar metrics of the plan, with the count of each step status."""
        values, counts = np.unique(self.statuses.astype(str), return_counts=True)
        return {
            **super().summary(),
            "hqp_statuses": {str(v): int(c) for v, c in zip(values, counts, strict=True)},
            "max_relaxation": float(self.relaxation.max(initial=0.0)),
            "median_solve_time_us": float(np.median(self.solve_time) * 1e6)
            if self.solve_time.size
            else 0.0,
        }

    def columns(self) -> dict[str, np.ndarray]:
        """The plan's columns plus each level's residual and the relaxation."""
        cols = super().columns()
        for i, name in enumerate(self.level_names):
            cols[f"hqp.residual.{name}"] = self.residuals[:, i]
        cols["hqp.relaxation"] = self.relaxation
        return cols


class _Log:
    """Per-step outcomes of a run, allocated up front."""

    def __init__(self, n: int, names: tuple[str, ...]) -> None:
        self.k = 0
        self.names = names
        self.statuses = np.full(n, "", dtype=object)
        self.residuals = np.zeros((n, len(names)))
        self.relaxation = np.zeros(n)
        self.solve_time = np.zeros(n)

    def add(self, result: HQPResult) -> None:
        k = self.k
        if k < self.statuses.shape[0]:
            self.statuses[k] = result.status
            self.residuals[k] = [lv.residual for lv in result.levels]
            self.relaxation[k] = result.relaxation
            self.solve_time[k] = result.solve_time
        self.k = k + 1


class HierarchicalPlanner(KinematicPlanner):
    r"""Closed-loop inverse kinematics with the hierarchical QP (SPEC §11).

    Offline (:meth:`run`, :meth:`velocity`) it plans on the planned state like
    :class:`~.planner.ClosedLoopPlanner`, with δ̂ = 0 and ζ_prev the previous
    planned velocity; online (:meth:`step`) it plans from the estimated state
    with the controller's disturbance estimate.

    Parameters
    ----------
    model
        The nominal UVMS: kinematics, M*, n* (no current, no payload), B^+, bounds.
    primary
        End-effector task.
    secondary
        Coordination task of (39), or None.
    self_motion
        Self-motion damping α(t) K_ζ of (7) in the regularization, or None.
    dt
        Planning period Δt [s].
    roll
        Static-roll placement (:class:`~.roll.StaticRoll`, roll ``"fixed"`` only) or None.
    settings
        :class:`HQPSettings` (default: strict, daqp, roll fixed, task form).
    metric
        The SPD metric Q (6+n, 6+n) of the regularization (and of the
        closed-form-equivalent coordination level); default the identity.
    """

    def __init__(
        self,
        model: UVMSModel,
        primary: EndEffectorTask,
        secondary: CoordinationTask | None = None,
        self_motion: SelfMotionTask | None = None,
        dt: float = 0.02,
        roll: StaticRoll | None = None,
        settings: HQPSettings | None = None,
        metric: np.ndarray | None = None,
    ) -> None:
        super().__init__(model, primary, secondary, self_motion, dt, roll)
        self.settings = settings if settings is not None else HQPSettings()
        s = self.settings
        size = model.n_dof
        if s.v_max.shape != (size,):
            raise DimensionError("hqp.v_max", (size,), s.v_max.shape)
        if roll is not None and s.roll != "fixed":
            raise ParameterError("hqp.roll", "a static-roll plan needs roll 'fixed'")
        if s.secondary == "closed_form" and secondary is None:
            raise ParameterError("hqp.secondary", "'closed_form' needs a coordination task")
        mask = model.thrusters.actuated.copy() if s.roll == "fixed" else np.ones(size, bool)
        self.index = np.flatnonzero(mask)
        q_metric = np.eye(size) if metric is None else np.asarray(metric, dtype=float)
        if q_metric.shape != (size, size):
            raise DimensionError("metric", (size, size), q_metric.shape)
        if not np.allclose(q_metric, q_metric.T, rtol=0.0, atol=1e-12):
            raise ParameterError("metric", "the HQP metric must be symmetric")
        self.metric = q_metric
        q_a = q_metric[np.ix_(self.index, self.index)]
        try:
            self._r_q = np.linalg.cholesky(q_a).T  # R_Qᵀ R_Q = Q on the variables
        except np.linalg.LinAlgError as exc:
            raise ParameterError("metric", "the HQP metric must be positive definite") from exc
        k_zeta = self_motion.K_zeta if self_motion is not None else np.zeros(size)
        self._r_k = self._r_q * np.sqrt(k_zeta[self.index])[None, :]  # R_Q K^{1/2}
        joints = model.params.manipulator.joints
        self._q_lower = np.array([j.lower for j in joints])
        self._q_upper = np.array([j.upper for j in joints])
        th = model.thrusters
        half = 0.5 * (th.upper - th.lower)
        self._half = half
        self._holding_rows = np.r_[
            np.ones(th.n_thrusters), np.full(th.n_joints, s.holding_joint_weight)
        ]
        self._b_scaled = np.ascontiguousarray(th.B_pinv / half[:, None])  # B^+ over F_s
        mid = 0.5 * (th.upper + th.lower) / half
        self._f_upper = mid + (1.0 - s.actuator_margin)
        self._f_lower = mid - (1.0 - s.actuator_margin)
        self._zero = np.zeros(size)
        self._zero.setflags(write=False)
        self._no_force = np.zeros((0, 0))
        self._no_rows = np.zeros((0, self.index.shape[0]))
        self._no_rhs = np.zeros(0)
        self._stacked = np.ascontiguousarray(np.concatenate((self._r_q, self._r_k)))
        self._row_scale = np.ones(2 * self.index.shape[0])
        self.level_names = self._level_names()
        hits = np.flatnonzero(self.index == 4)
        self._pitch = int(hits[0]) if hits.size else -1  # the pitch rate among the variables
        inputs = [f"T{i + 1}" for i in range(th.n_thrusters)] + [
            f"tau_m{i + 1}" for i in range(th.n_joints)
        ]
        self._box_labels = tuple(VELOCITIES[i] if i < len(VELOCITIES) else f"zeta{i}"
                                 for i in self.index)  # fmt: skip
        self._row_labels = tuple(
            [f"{name} upper" for name in inputs] + [f"{name} lower" for name in inputs]
        )
        self._log: _Log | None = None
        self._hold: np.ndarray | None = None  # holding force of the last built step
        self._restoring = model.with_options(damping=False, lift=False)

    # ------------------------------------------------------------------ structure
    def _level_names(self) -> tuple[str, ...]:
        s = self.settings
        names: list[str] = []
        if s.roll != "fixed":
            names.append("roll")
        names.append("end_effector")
        if self.secondary is not None:
            names.append("coordination")
        extras = sorted(
            [(lvl, name) for lvl, name in ((s.effort_level, "effort"),
                                           (s.gradient_level, "effort_gradient"),
                                           (s.holding_level, "holding"))
             if lvl is not None],
            key=lambda x: x[0],
        )  # fmt: skip
        for lvl, name in extras:
            names.insert(min(lvl, len(names)), name)
        names.append("regularization")
        return tuple(names)

    @property
    def variant(self) -> str:
        """``"hqp-strict"`` or ``"hqp-weighted"``."""
        return f"hqp-{self.settings.mode}"

    # ------------------------------------------------------------------ building
    def _damped(self, sqrt_alpha: float) -> np.ndarray:
        """``[R_Q; √α R_Q K_ζ^{1/2}]`` (2n, n): ``‖·ζ‖² = ‖ζ‖²_Q + ζᵀ D^{1/2} Q D^{1/2} ζ``."""
        m = self.index.shape[0]
        self._row_scale[m:] = sqrt_alpha
        return self._stacked * self._row_scale[:, None]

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
            The configuration planned from (planned offline, estimated online).
        t
            Time [s].
        zeta_prev
            Velocity at the start of the step (6+n,) [m/s, rad/s] (default 0).
        delta_hat
            Disturbance estimate δ̂ (6+n,) [N, N·m] (default 0).
        """
        s = self.settings
        idx = self.index
        zp = self._zero if zeta_prev is None else np.asarray(zeta_prev, dtype=float)
        dh = self._zero if delta_hat is None else np.asarray(delta_hat, dtype=float)
        xi = conf.xi
        needs_force = s.actuator or s.effort_level is not None or s.effort_weight > 0.0
        M, bias = self._no_force, self._no_rhs
        self._hold = None
        if needs_force:
            M = self.model.mass_matrix(xi)
            bias = self.model.bias_forces(xi, zp)
            if s.actuator:  # for the report of rows widened to their holding force
                self._hold = self._b_scaled @ (bias - dh)
        lb, ub, E, e, G, h = _hard_constraints(
            idx, s.v_max, xi[6:], self._q_lower, self._q_upper, s.joint_margin, s.joint_gain,
            self.dt, M, bias, zp, dh, self._b_scaled, self._f_lower, self._f_upper,
            s.holding_headroom,
        )  # fmt: skip
        holding = None
        if s.holding_level is not None:
            holding = self._holding_task(xi, dh)
            if s.actuator:  # the holding force moves with the configuration over the step
                d = (self.dt / self._half)[:, None] * holding[0]
                m_rows = E.shape[0]
                G[:m_rows] += d
                G[m_rows:] -= d
        if s.pitch_limit is not None and self._pitch >= 0:  # θ̇ ≈ q (pitch rate) at small roll
            k, lim = self._pitch, s.pitch_limit
            # outside the limit (an estimate can be) only moving further out is forbidden
            ub[k] = min(ub[k], max(s.joint_gain * (lim - xi[4]) / self.dt, 0.0))
            lb[k] = max(lb[k], min(-s.joint_gain * (xi[4] + lim) / self.dt, 0.0))
        if not s.actuator:
            G, h = self._no_rows, self._no_rhs
        damping = self.self_motion is not None
        sqrt_alpha = (
            np.sqrt(float(self.self_motion.schedule(t))) if self.self_motion is not None else 0.0
        )
        levels: dict[str, Level] = {}
        if s.roll == "task":
            a = np.zeros((1, idx.shape[0]))
            a[0, 3] = 1.0
            levels["roll"] = Level("roll", a, np.zeros(1))
        v_e = self.primary.compute_target(conf, t, self.dt)
        levels["end_effector"] = Level("end_effector", conf.jacobian[:, idx], v_e)
        if self.secondary is not None:
            j_s = self.secondary.compute_jacobian(conf)[:, idx]
            v_s = self.secondary.compute_target(conf, t, self.dt)
            if s.secondary == "task":
                levels["coordination"] = Level("coordination", j_s, v_s)
            else:
                # ‖ζ − J_s^+ v_s‖²_Q (+ ‖ζ‖²_{D½QD½}): (41), and (7) with damping.
                zeta_s = np.linalg.pinv(j_s, rcond=RCOND) @ v_s
                a, b = self._r_q, self._r_q @ zeta_s
                if damping:
                    a = self._damped(sqrt_alpha)
                    b = np.concatenate((b, np.zeros(idx.shape[0])))
                levels["coordination"] = Level("coordination", a, b)
        if s.effort_level is not None:
            levels["effort"] = Level("effort", E, -e)
        if s.gradient_level is not None:
            levels["effort_gradient"] = Level(
                "effort_gradient", np.eye(idx.shape[0]), self._effort_gradient_target(xi, dh)
            )
        if holding is not None:
            a_h, b_h = holding
            w = self._holding_rows[:, None]
            a_h, b_h = w * a_h, w[:, 0] * b_h
            s1 = np.linalg.norm(a_h, 2)
            if self.secondary is not None and s.holding_anchor > 0.0:
                # the heading and the arm's swing (ψ, q1 rows of (39)) held to their targets
                rows = list(_LATERAL_ROWS)
                a_h = np.concatenate((a_h, s.holding_anchor * s1 * j_s[rows]))
                b_h = np.concatenate((b_h, s.holding_anchor * s1 * v_s[rows]))
            if s.holding_damping > 0.0:
                a_h = np.concatenate((a_h, s.holding_damping * s1 * np.eye(idx.shape[0])))
                b_h = np.concatenate((b_h, np.zeros(idx.shape[0])))
            levels["holding"] = Level("holding", a_h, b_h)
        # ‖ζ‖²_Q (+ α‖ζ‖²_{K½QK½}) (+ w_e ‖F/F_s‖²)
        a = self._damped(sqrt_alpha) if damping and s.secondary == "task" else self._r_q
        b = np.zeros(a.shape[0])
        if s.effort_weight > 0.0:
            w = np.sqrt(s.effort_weight)
            a = np.concatenate((a, w * E))
            b = np.concatenate((b, -w * e))
        levels["regularization"] = Level("regularization", a, b)
        return TaskStack(
            levels=tuple(levels[name] for name in self.level_names),
            lb=lb, ub=ub, G=G, h=h, coordinates=idx, size=self.model.n_dof, anchor=zp[idx],
            box_labels=self._box_labels, row_labels=self._row_labels if s.actuator else (),
        )  # fmt: skip

    def static_effort(self, xi: np.ndarray, delta_hat: np.ndarray | None = None) -> float:
        """c(ξ) = ‖diag(1/F_s) B^+ (g*(ξ) − δ̂)‖², the normalized holding effort at rest."""
        dh = self._zero if delta_hat is None else delta_hat
        f = self._b_scaled @ (self._restoring.bias_forces(xi, self._zero) - dh)
        return float(f @ f)

    def payload_force(self, xi: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """f_E (3,) [N], NED: the end-effector force that explains δ̂'s joint rows.

        A payload is a force at the end-effector, constant in NED; on the
        joints it acts only through ``J_{p,q}ᵀ f_E`` (J_{p,q} the position rows
        and joint columns of J), so ``f_E = (J_{p,q}ᵀ)^+ δ̂_q``.
        """
        j_pq = self.model.jacobian(xi)[:3, 6:]
        return np.linalg.pinv(j_pq.T, rcond=self.settings.rcond) @ delta_hat[6:]

    def holding_force(
        self, xi: np.ndarray, f_E: np.ndarray, rest: np.ndarray | None = None
    ) -> np.ndarray:
        """B⁺ (g*(ξ) − J_pᵀ(ξ) f_E − rest) (5+n,) [N, N·m]: the actuator force that holds ξ.

        ``f_E`` the end-effector force (:meth:`payload_force`), ``rest`` (6+n,)
        the part of δ̂ that does not move with the configuration (default 0).
        """
        tau = self._restoring.bias_forces(xi, self._zero)
        tau = tau - self.model.jacobian(xi)[:3].T @ f_E
        if rest is not None:
            tau = tau - rest
        return self.model.thrusters.B_pinv @ tau

    def _holding_task(self, xi: np.ndarray, delta_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``A ζ = −F_h(ξ)/T_h`` with ``A = ∂F_h/∂ξ J_ξ⁻¹`` on the variables (Gauss–Newton).

        Returns the unweighted rows (A (5+n, n_var), b (5+n,)); the level adds
        the weights, the damping and the anchor (:meth:`build_stack`).
        """
        f_E = self.payload_force(xi, delta_hat)
        rest = delta_hat - self.model.jacobian(xi)[:3].T @ f_E
        f0, d = _forward_jacobian(lambda x: self.holding_force(x, f_E, rest), xi)
        a = (d @ state_transform_inverse(xi))[:, self.index]  # Ḟ_h = ∂F_h/∂ξ J_ξ⁻¹ ζ
        return a, -f0 / self.settings.holding_time

    def _effort_gradient_target(self, xi: np.ndarray, delta_hat: np.ndarray) -> np.ndarray:
        """``−k_g J_ξ^{-T} ∇_ξ c`` on the variables: steepest descent of c(ξ) in ζ."""
        _, grad = _forward_jacobian(lambda x: np.array([self.static_effort(x, delta_hat)]), xi)
        g_zeta = state_transform_inverse(xi).T @ grad[0]  # ċ = ∇cᵀ J_ξ^{-1} ζ
        return -self.settings.gradient_gain * g_zeta[self.index]

    # ------------------------------------------------------------------ solving
    def solve(
        self,
        conf: Configuration,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> HQPResult:
        """Plan the step [t, t + Δt] at ``conf`` (:meth:`build_stack`, then :func:`solve_stack`).

        When no level can be solved ζ_prev (clipped to the bounds) is returned
        with the failing status.
        """
        stack = self.build_stack(conf, t, zeta_prev, delta_hat)
        fallback = None if zeta_prev is None else np.asarray(zeta_prev, float)[self.index]
        result = solve_stack(stack, self.settings, fallback)
        widened = self._beyond_holding()
        if widened:  # reported like a relaxation: the bound was not kept
            result = replace(
                result,
                status=_worst([result.status, "relaxed"]),
                relaxed=(*result.relaxed, *widened),
            )
        return result

    def _beyond_holding(self) -> tuple[str, ...]:
        """Actuators whose holding force B⁺(n − δ̂) at the last built step is beyond its bound."""
        hold = self._hold
        if hold is None:
            return ()
        above, below = hold > self._f_upper, hold < self._f_lower
        if not (above.any() or below.any()):
            return ()
        m = hold.shape[0]
        up, low = self._row_labels[:m], self._row_labels[m : 2 * m]
        return tuple(f"{up[i]} (holding)" for i in np.flatnonzero(above)) + tuple(
            f"{low[i]} (holding)" for i in np.flatnonzero(below)
        )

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
        xi_hat: np.ndarray,
        t: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
    ) -> tuple[np.ndarray, HQPResult]:
        """Online planning from the estimated state.

        Parameters
        ----------
        xi_hat
            Estimated generalized position ξ̂ (6+n,) [m, rad].
        t
            Time [s].
        zeta_prev
            Velocity at the start of the period (6+n,) [m/s, rad/s]: the
            estimate ζ̂ (or the previous ζ_d); it enters τ(ζ) and n*.
        delta_hat
            The controller's latest disturbance estimate δ̂ (6+n,) [N, N·m].

        Returns
        -------
        zeta_d
            The planned velocity over [t, t + Δt] (6+n,).
        result
            The step's :class:`HQPResult` (status per level, residuals, times).
        """
        xi = np.asarray(xi_hat, dtype=float)
        if xi.shape != (self.model.n_dof,):
            raise DimensionError("xi_hat", (self.model.n_dof,), xi.shape)
        result = self.solve(Configuration.of(self.model, xi), t, zeta_prev, delta_hat)
        return result.zeta, result

    def run(self, xi0: np.ndarray | None = None, duration: float | None = None) -> HQPPlan:
        """Plan offline (as :meth:`~.planner.KinematicPlanner.run`), with per-step outcomes."""
        T = self.trajectory.duration if duration is None else float(duration)
        log = _Log(round(T / self.dt) + 1, self.level_names)
        self._log = log
        try:
            plan = super().run(xi0, duration)
        finally:
            self._log = None
        n = plan.time.shape[0]
        base = {f.name: getattr(plan, f.name) for f in dataclasses.fields(Plan)}
        return HQPPlan(
            **base,
            statuses=log.statuses[:n], level_names=log.names, residuals=log.residuals[:n],
            relaxation=log.relaxation[:n], solve_time=log.solve_time[:n],
        )  # fmt: skip


def build_hqp_planner(
    model: UVMSModel,
    config: PlannerConfig,
    settings: HQPSettings | None = None,
    xi0: np.ndarray | None = None,
    metric: np.ndarray | None = None,
) -> HierarchicalPlanner:
    """The hierarchical planner over the tasks of ``config`` (as :func:`~.planner.build_planner`).

    ``config.variant`` picks the tasks: ``pinv`` the end-effector task only
    (metric I), ``c2`` with the coordination task, ``c1`` also with the
    self-motion damping. ``metric`` defaults to :func:`hqp_metric`.
    """
    t = build_tasks(model, config, xi0)
    return HierarchicalPlanner(
        model, t.primary, t.secondary, t.self_motion, config.dt, t.roll, settings,
        hqp_metric(config) if metric is None else metric,
    )  # fmt: skip
