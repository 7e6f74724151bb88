"""Tasks of the redundancy resolution, (6)–(7) and (39), and the hierarchical QP's, as objects.

A task is a least-squares objective over the velocity ζ of one planning step
(:class:`QPTask`, :meth:`QPTask.compute_qp_objective`); a velocity task
``J ζ = feedforward − K e`` (:class:`Task`) is also what the closed-form
resolvers take. One module per task; the contracts in :mod:`.task` and
:mod:`.step`, docs/model.md §8.
"""

from .coordination import ClosedFormCoordinationTask, CoordinationTask, coordination_matrix
from .effort import EffortTask
from .effort_gradient import EffortGradientTask
from .end_effector import EndEffectorTask
from .holding import HoldingTask
from .regularization import MetricFactor, RegularizationTask, default_metric
from .roll import RollTask
from .self_motion import SelfMotionTask
from .step import ActuatorScaling, ForceMap, StepContext, actuator_scaling
from .task import Configuration, Objective, QPTask, Task

__all__ = [
    "ActuatorScaling",
    "ClosedFormCoordinationTask",
    "Configuration",
    "CoordinationTask",
    "EffortGradientTask",
    "EffortTask",
    "EndEffectorTask",
    "ForceMap",
    "HoldingTask",
    "MetricFactor",
    "Objective",
    "QPTask",
    "RegularizationTask",
    "RollTask",
    "SelfMotionTask",
    "StepContext",
    "Task",
    "actuator_scaling",
    "coordination_matrix",
    "default_metric",
]
