"""Whole-path trajectory optimization of ξ_d(t) (docs/trajopt.md): settings, transcription, SQP.

The reference ξ_d(t) is a cubic B-spline over the whole horizon
(:mod:`.spline`); the end-effector task, joint, pitch, velocity, acceleration
and actuator bounds are constraints at collocation points, the predicted
energy ∫‖B⁺(M*ζ̇ + n*)‖² dt with the declared payload plus smoothness and the
coordination task (39) the objective (:mod:`.problem`); an SQP of sparse QPs
through qpsolvers solves it (:mod:`.sqp`); :class:`TrajoptPlanner` returns a
:class:`~..planner.Plan` like the closed form's (:mod:`.planner`); the receding
horizon re-optimizes a window of it in the loop (:mod:`.receding`, planner ``rhc``).
"""

from .clearance import HullClearance, hull_clearance
from .planner import TrajoptPlan, TrajoptPlanner, build_trajopt_planner
from .problem import Evaluation, QPSubproblem, TrajoptProblem
from .receding import (
    RecedingHorizon,
    RecedingPlan,
    RecedingSettings,
    UpdateRecord,
    build_receding_horizon,
)
from .settings import BACKENDS, TrajoptSettings
from .spline import CubicBSpline
from .sqp import STATUSES, IterationRecord, QPOutcome, SQPResult, solve_qp, solve_sqp

__all__ = [
    "BACKENDS",
    "STATUSES",
    "CubicBSpline",
    "Evaluation",
    "HullClearance",
    "IterationRecord",
    "QPOutcome",
    "QPSubproblem",
    "RecedingHorizon",
    "RecedingPlan",
    "RecedingSettings",
    "SQPResult",
    "TrajoptPlan",
    "TrajoptPlanner",
    "TrajoptProblem",
    "TrajoptSettings",
    "UpdateRecord",
    "build_receding_horizon",
    "build_trajopt_planner",
    "hull_clearance",
    "solve_qp",
    "solve_sqp",
]
