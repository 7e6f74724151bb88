"""Motion planning: trajectories, tasks, α(t), closed-form redundancy resolution."""

from .closed_form import ClosedFormResolver, Variant, WReading, paper_motion_distribution
from .config import SCENARIOS, PlannerConfig, load_scenario
from .planner import ClosedLoopPlanner, Plan, build_planner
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
    "HalfSineProfile",
    "HelixPath",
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
    "build_planner",
    "coordination_matrix",
    "load_scenario",
    "paper_circle",
    "paper_line",
    "paper_motion_distribution",
]
