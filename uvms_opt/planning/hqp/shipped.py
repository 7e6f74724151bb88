r"""The shipped stacks: the levels and limits a scenario's ``[planner.hqp]`` table describes.

:func:`shipped_stack` turns an :class:`~.settings.HQPSettings` and the tasks
of a closed-form variant into the levels and limits
:func:`~.planner.build_hqp_planner` gives the planner. docs/model.md §8.
"""

from __future__ import annotations

import numpy as np

from ...model.uvms import UVMSModel
from ..limits import ActuatorLimit, JointLimit, Limit, PitchLimit, VelocityLimit
from ..tasks import (
    ClosedFormCoordinationTask,
    CoordinationTask,
    EffortGradientTask,
    EffortTask,
    EndEffectorTask,
    HoldingTask,
    QPTask,
    RegularizationTask,
    RollTask,
    SelfMotionTask,
)
from .settings import HQPSettings

__all__ = ["shipped_stack"]


def shipped_stack(
    model: UVMSModel,
    primary: EndEffectorTask,
    secondary: CoordinationTask | None,
    self_motion: SelfMotionTask | None,
    settings: HQPSettings,
    metric: np.ndarray,
) -> tuple[list[list[QPTask]], list[Limit]]:
    """The levels and limits that ``settings`` (a ``[planner.hqp]`` table) describe.

    Levels: ``roll`` (with ``roll = "task"``), ``end_effector``, ``coordination``
    (task or closed-form form), then ``effort``, ``effort_gradient`` and
    ``holding`` inserted at their ``*_level`` positions (in that order of
    position), and ``regularization`` last. Limits: velocity bounds, joint
    dampers, the pitch limit (if set) and actuator feasibility (if on),
    which carries the holding force's change when the holding task is there.
    """
    s = settings
    names: list[str] = []
    tasks: dict[str, QPTask] = {}
    if s.roll != "fixed":
        names.append("roll")
        tasks["roll"] = RollTask()
    names.append("end_effector")
    tasks["end_effector"] = primary
    if secondary is not None:
        names.append("coordination")
        tasks["coordination"] = (
            secondary if s.secondary == "task"
            else ClosedFormCoordinationTask(secondary, metric, self_motion)
        )  # fmt: skip
    holding = None
    extras: list[tuple[int, str, QPTask]] = []
    if s.effort_level is not None:
        extras.append((s.effort_level, "effort", EffortTask()))
    if s.gradient_level is not None:
        extras.append((s.gradient_level, "effort_gradient",
                       EffortGradientTask(model, s.gradient_gain)))  # fmt: skip
    if s.holding_level is not None:
        holding = HoldingTask(model, s.holding_time, s.holding_joint_weight, s.holding_damping,
                              secondary, s.holding_anchor, s.rcond)  # fmt: skip
        extras.append((s.holding_level, "holding", holding))
    for lvl, name, task in sorted(extras, key=lambda x: x[0]):
        names.insert(min(lvl, len(names)), name)
        tasks[name] = task
    names.append("regularization")
    tasks["regularization"] = RegularizationTask(
        metric, self_motion if s.secondary == "task" else None, s.effort_weight
    )
    limits: list[Limit] = [VelocityLimit(s.v_max), JointLimit(model, s.joint_margin, s.joint_gain)]
    if s.pitch_limit is not None:
        limits.append(PitchLimit(s.pitch_limit, s.joint_gain))
    if s.actuator:
        limits.append(ActuatorLimit(model, s.actuator_margin, s.holding_headroom, holding))
    return [[tasks[name]] for name in names], limits
