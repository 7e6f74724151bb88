"""The settings of the whole-path trajectory optimization (``[planner.trajopt]``).

:class:`TrajoptSettings` holds every choice of the transcription (the knot
grid, the tolerances of the end-effector task, the weights of the objective,
the bounds) and of the SQP (backend, iterations, tolerances); each field is
checked when the settings are made, so a bad value stops the run before any
work with a one-line :class:`~uvms_opt.exceptions.ParameterError` naming
``planner.trajopt.<field>`` and the accepted range. ``[planner.trajopt]`` of a
scenario file holds the same keys (docs/trajopt.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...exceptions import ParameterError
from ..limits.velocity import DEFAULT_V_MAX
from .clearance import DEFAULT_CLEARANCE_MARGIN
from .table import TableSettings

__all__ = [
    "BACKENDS",
    "CURRENTS",
    "DEFAULT_A_MAX",
    "HESSIANS",
    "WARM_STARTS",
    "TrajoptSettings",
    "resolve_backend",
]

BACKENDS = ("auto", "piqp", "clarabel", "osqp", "proxqp", "highs")
"""The qpsolvers backends with a sparse interface the SQP accepts; ``auto`` is PIQP
where it is installed (the ``backends`` extra), else Clarabel (which cvxpy brings):
docs/trajopt.md, "Backends", for the measurement that chose them."""


WARM_STARTS = ("c1_heading_held", "c1")
"""The SQP's starting plans: the c1 plan (``c1``), or the c1 plan with the heading ψ and the
first joint q1 held at their initial values (``c1_heading_held``, the default): docs/trajopt.md,
"Warm start", for the measurement that chose it."""

CURRENTS = ("none", "paper")
"""The currents a plan may declare: still water (``none``, the default) or the paper's current
(38) (``paper``; docs/model.md), an assumption the paper's controller does not make."""

HESSIANS = ("exact", "gauss_newton")
"""The QP's Hessian: the Lagrangian's, convexified per point (``exact``), or Gauss–Newton's
``2 JᵀJ`` with the end-effector rows' curvature (``gauss_newton``): docs/trajopt.md."""


def resolve_backend(name: str) -> str:
    """The backend ``name`` stands for (``auto``: piqp if qpsolvers has it, else clarabel)."""
    if name != "auto":
        return name
    import qpsolvers

    return "piqp" if "piqp" in qpsolvers.available_solvers else "clarabel"


DEFAULT_A_MAX = (0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 2.0, 2.0, 2.0)
"""The shipped bounds on ζ̇ [m/s², rad/s²] for [u, v, w, p, q, r, q̇1, q̇2, q̇3]."""

_FIELD = "planner.trajopt"

# name: (low, high, low open, unit) for the scalar fields
_RANGES: dict[str, tuple[float, float, bool, str]] = {
    "knot_spacing": (0.05, 5.0, False, "s"),
    "ee_position_tolerance": (1e-6, 0.01, False, "m"),
    "ee_orientation_tolerance_deg": (1e-4, 1.0, False, "deg"),
    "energy_weight": (0.0, 1e6, False, "1"),
    "coordination_weight": (0.0, 1e9, False, "N²·s per rad²·s"),
    "smoothness_weight": (0.0, 1e9, False, "N²·s per (m/s³)²·s"),
    "actuator_margin": (0.0, 1.0, False, "fraction of each bound"),
    "joint_torque_margin": (0.0, 10.0, False, "N·m"),
    "pitch_limit_deg": (0.0, 80.0, False, "deg"),
    "joint_margin_deg": (0.0, 45.0, False, "deg"),
    "clearance_margin": (0.0, 0.5, False, "m"),
    "payload_mass": (0.0, 1e3, False, "kg"),
    "payload_net_weight": (-1e4, 1e4, False, "N"),
    "max_iterations": (1, 500, False, "iterations"),
    "kkt_tolerance": (1e-12, 1.0, True, "relative"),
    "feasibility_tolerance": (1e-12, 1.0, True, "scaled rows"),
    "proximal_weight": (0.0, 1e6, False, "per unit²"),
    "screen": (0.0, 1.0, False, "fraction of a row's half range"),
    "sample_position_limit": (1e-6, 1.0, False, "m"),
    "sample_orientation_limit_deg": (1e-4, 10.0, False, "deg"),
}


@dataclass(frozen=True)
class TrajoptSettings(TableSettings):
    """How the whole-path trajectory optimization transcribes and solves (docs/trajopt.md).

    Attributes
    ----------
    knot_spacing
        Target spacing of the B-spline knots [s]; the horizon is cut into
        ``round(T / knot_spacing)`` equal intervals.
    ee_position_tolerance, ee_orientation_tolerance_deg
        The end-effector task's box at every collocation point (the knots and
        the intervals' midpoints): ``|p_E − p_Ed|`` per axis [m] and the
        attitude error per axis [deg].
    energy_weight
        Weight of the predicted energy ``∫‖B⁺(M*ζ̇ + n*)‖² dt`` [N²·s].
    coordination_weight
        Weight of ``∫‖η_s − η_sd‖² dt``, the coordination task (39) as a soft term.
    smoothness_weight
        Weight of ``∫‖ξ⃛‖² dt`` (the spline's jerk, constant per interval).
    actuator_margin
        μ_a ∈ [0, 1): the predicted ``B⁺τ`` within ``±(1 − μ_a)`` of each bound.
    joint_torque_margin
        An absolute margin on the joint motors [N·m]: the predicted joint torque
        within ``±(τ_max − margin)`` as well (the tighter of this and μ_a rules):
        room for what the closed loop adds to the plan's torque (docs/trajopt.md,
        "The joint-torque margin"). It must be below each joint's half range.
    final_rest
        Whether the plan ends at rest, ``ξ̇(T) = 0`` (the offline plan of a whole
        trajectory, which ends at rest; of the receding horizon's windows, those that
        reach the horizon's end).
    pitch_limit_deg
        ``|θ| ≤`` this [deg] at every collocation point.
    joint_margin_deg
        The joints kept this far inside their limits [deg].
    clearance_margin
        Links 2 … n and the payload kept this far outside the hull at every
        collocation point [m] (:mod:`.clearance`; the default
        :data:`~.clearance.DEFAULT_CLEARANCE_MARGIN`, docs/trajopt.md).
    v_max, a_max
        Bounds on ``|ζ|`` [m/s, rad/s] and ``|ζ̇|`` [m/s², rad/s²] per coordinate (6+n,).
    declared_current
        The current the plan's dynamics carry (:data:`CURRENTS`): ``none``, still water,
        or ``paper``, the current of (38), declared as the payload is (docs/trajopt.md,
        "The joint-torque margin and the plan's end"); the receding horizon's windows
        stay in still water (their δ̂ carries the current).
    payload_mass, payload_net_weight
        The *declared* payload at the end-effector [kg], [N] (weight less
        buoyancy, downward) that the plan's dynamics carry; None: the
        scenario's true payload (:meth:`declared_payload`). The paper's
        controller makes no such assumption.
    backend
        The qpsolvers backend of the QP subproblems (:data:`BACKENDS`; ``auto``:
        :func:`resolve_backend`).
    max_iterations
        SQP iterations at most.
    kkt_tolerance
        Stationarity ``‖∇f + ∇cᵀλ‖_∞ ≤ tol · max(1, ‖∇f‖_∞)`` for ``optimal``.
    feasibility_tolerance
        Largest violation of a scaled constraint row for ``optimal``.
    proximal_weight
        ρ of the proximal term ``½ρ‖Δx‖²`` that keeps each QP strictly convex.
    screen
        A QP carries the end-effector rows and every row within this fraction
        of its half range from a bound; a row left out that the step violates
        is added and the QP solved again (1: every row, always).
    warm_start
        The plan the SQP starts from (:data:`WARM_STARTS`).
    hessian
        The QP subproblem's Hessian (:data:`HESSIANS`).
    sample_position_limit, sample_orientation_limit_deg
        The sampled plan's end-effector error (norms, at every planning
        period) beyond which it is ``degraded`` even from an optimal SQP
        [m], [deg]: between the points the spline is not constrained.
    """

    TABLE = _FIELD

    knot_spacing: float = 0.5
    ee_position_tolerance: float = 2e-4
    ee_orientation_tolerance_deg: float = 0.02
    energy_weight: float = 1.0
    coordination_weight: float = 100.0
    smoothness_weight: float = 1.0
    actuator_margin: float = 0.1
    joint_torque_margin: float = 0.0
    final_rest: bool = False
    declared_current: str = "none"
    pitch_limit_deg: float = 30.0
    joint_margin_deg: float = 5.0
    clearance_margin: float = DEFAULT_CLEARANCE_MARGIN
    v_max: tuple[float, ...] = DEFAULT_V_MAX
    a_max: tuple[float, ...] = DEFAULT_A_MAX
    payload_mass: float | None = None
    payload_net_weight: float | None = None
    backend: str = "auto"
    max_iterations: int = 40
    kkt_tolerance: float = 1e-4
    feasibility_tolerance: float = 1e-6
    proximal_weight: float = 1e-3
    screen: float = 0.5
    warm_start: str = "c1_heading_held"
    hessian: str = "exact"
    sample_position_limit: float = 1e-3
    sample_orientation_limit_deg: float = 0.1

    def __post_init__(self) -> None:
        for name, (low, high, low_open, unit) in _RANGES.items():
            value = getattr(self, name)
            if value is None and name.startswith("payload"):
                continue
            if name == "max_iterations":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise ParameterError(f"{_FIELD}.{name}", f"expected an integer, got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ParameterError(f"{_FIELD}.{name}", f"expected a number, got {value!r}")
            v = float(value)
            below = v <= low if low_open else v < low
            if (
                not math.isfinite(v)
                or below
                or v > high
                or (name == "actuator_margin" and v >= 1.0)
            ):
                bracket = "(" if low_open else "["
                close = ")" if name == "actuator_margin" else "]"
                raise ParameterError(
                    f"{_FIELD}.{name}",
                    f"must be in {bracket}{low:g}, {high:g}{close} [{unit}], got {value!r}",
                )
        if not isinstance(self.final_rest, (bool, np.bool_)):
            raise ParameterError(
                f"{_FIELD}.final_rest", f"expected true or false, got {self.final_rest!r}"
            )
        for name in ("v_max", "a_max"):
            vec = np.asarray(getattr(self, name), dtype=float)
            if vec.ndim != 1 or vec.size < 7 or not np.all(np.isfinite(vec)) or np.any(vec <= 0):
                raise ParameterError(
                    f"{_FIELD}.{name}",
                    f"expected 6 + n finite numbers > 0, got {getattr(self, name)!r}",
                )
            object.__setattr__(self, name, tuple(float(x) for x in vec))
        for name, accepted in (("backend", BACKENDS), ("warm_start", WARM_STARTS),
                               ("hessian", HESSIANS), ("declared_current", CURRENTS)):  # fmt: skip
            if getattr(self, name) not in accepted:
                raise ParameterError(
                    f"{_FIELD}.{name}",
                    f"expected one of {list(accepted)}, got {getattr(self, name)!r}",
                )

    def declared_payload(self, true_mass: float, true_net_weight: float) -> tuple[float, float]:
        """(mass [kg], net weight [N]) the plan carries, from the scenario's true payload.

        Without ``payload_mass``, the true mass; without ``payload_net_weight``,
        the true net weight scaled by the declared mass (the same density), or
        the true net weight if the true mass is 0.
        """
        mass = true_mass if self.payload_mass is None else float(self.payload_mass)
        if self.payload_net_weight is not None:
            return mass, float(self.payload_net_weight)
        if true_mass > 0.0:
            return mass, true_net_weight * mass / true_mass
        return mass, true_net_weight

    def with_changes(self, **changes: Any) -> TrajoptSettings:
        """A copy with ``changes`` (checked again)."""
        return replace(self, **changes)

