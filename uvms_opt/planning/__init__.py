"""Motion planning: trajectories, tasks, α(t), closed-form and hierarchical-QP resolution."""

from .closed_form import ClosedFormResolver, Variant, WReading, paper_motion_distribution
from .config import SCENARIOS, PlannerConfig, load_scenario
from .hqp import (
    HierarchicalPlanner,
    HQPPlan,
    HQPResult,
    HQPSettings,
    build_hqp_planner,
    closed_form_equivalent,
)
from .planner import ClosedLoopPlanner, KinematicPlanner, Plan, build_planner
from .schedules import AlphaSchedule, alpha_printed
from .tasks import (
    Configuration,
    CoordinationTask,
    EndEffectorTask,
    SelfMotionTask,
    Task,
    coordination_matrix,
)
from .trajectories import (
    CirclePath,
    HalfSineProfile,
    HelixPath,
    LinePath,
    PolylinePath,
    Trajectory,
    paper_circle,
    paper_line,
)

__all__ = [
    "SCENARIOS",
    "AlphaSchedule",
    "CirclePath",
    "ClosedFormResolver",
    "ClosedLoopPlanner",
    "Configuration",
    "CoordinationTask",
    "EndEffectorTask",
    "HQPPlan",
    "HQPResult",
    "HQPSettings",
    "HalfSineProfile",
    "HelixPath",
    "HierarchicalPlanner",
    "KinematicPlanner",
    "LinePath",
    "Plan",
    "PlannerConfig",
    "PolylinePath",
    "SelfMotionTask",
    "Task",
    "Trajectory",
    "Variant",
    "WReading",
    "alpha_printed",
    "build_hqp_planner",
    "build_planner",
    "closed_form_equivalent",
    "coordination_matrix",
    "load_scenario",
    "paper_circle",
    "paper_line",
    "paper_motion_distribution",
]
