r"""The task contracts: what a level of the hierarchical QP holds, and the velocity task.

A task of one planning step is a least-squares objective over the velocity ζ
(6+n,) held over the step, ``½‖A ζ − b‖²`` (:class:`Objective`). The
closed-form resolvers use the velocity tasks (:class:`Task`) through their
Jacobian and target; the hierarchical QP asks every task for its objective
(:meth:`QPTask.compute_qp_objective`), given the step's context
(:class:`~.step.StepContext`). docs/model.md §8 states the contracts.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ...exceptions import DimensionError, ParameterError
from ...model.uvms import UVMSModel

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["Configuration", "Objective", "QPTask", "Task"]


@dataclass(frozen=True, eq=False)
class Configuration:
    """Kinematics of one state of the UVMS.

    Attributes
    ----------
    xi
        Generalized position (6+n,).
    rotation
        End-effector rotation R_E (3, 3), end-effector to NED.
    position
        End-effector position p_E in NED (3,) [m].
    jacobian
        J of (1) (6, 6+n).
    """

    xi: np.ndarray
    rotation: np.ndarray
    position: np.ndarray
    jacobian: np.ndarray

    @classmethod
    def of(cls, model: UVMSModel, xi: np.ndarray) -> Configuration:
        """Compute the configuration of ``xi`` with ``model``."""
        rotation, position, jacobian = model.pose_and_jacobian(xi)
        return cls(np.asarray(xi, dtype=float), rotation, position, jacobian)


class Objective(NamedTuple):
    r"""A least-squares objective ``½‖A ζ − b‖²`` over the velocity ζ.

    Attributes
    ----------
    A
        (k, 6+n): one column per coordinate of ζ. The planner keeps the
        columns of its variables (:attr:`~.step.StepContext.variables`); the
        other coordinates are held at zero over the step, so their columns
        do not matter. With ``on_variables``, (k, n_v): the columns of the
        variables only, in their order.
    b
        (k,), in the units of ``A ζ``.
    on_variables
        Whether ``A`` is already restricted to the variables (for a task
        computed on them, e.g. a metric factored on the variables).
    """

    A: np.ndarray
    b: np.ndarray
    on_variables: bool = False


def _weights(weight: object, name: str) -> np.ndarray | float | None:
    if weight is None:
        return None
    w = np.asarray(weight, dtype=float)
    if w.ndim > 1 or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ParameterError(f"{name}.weight", "expected None, a number >= 0 or a vector of them")
    return float(w) if w.ndim == 0 else w


class QPTask(ABC):
    r"""Anything a level of the hierarchical QP can hold: one objective per step.

    A subclass implements :meth:`compute_qp_objective`. Tasks of one level
    stack their rows (their residuals are weighed against each other by
    their ``weight``); levels are solved in strict priority
    (:class:`~uvms_opt.planning.hqp.HierarchicalPlanner`).

    Attributes
    ----------
    name
        The level's name in results when the task is alone in its level.
    weight
        None, a scalar or a vector (k,) of row weights ``w``: the objective
        becomes ``½‖diag(w)(A ζ − b)‖²``.
    """

    name: str = "task"
    weight: np.ndarray | float | None = None

    @abstractmethod
    def compute_qp_objective(self, step: StepContext) -> Objective:
        r"""The objective ``½‖A ζ − b‖²`` of this task for one planning step.

        Parameters
        ----------
        step
            The step's context: configuration, t [s], Δt [s], ζ_prev, δ̂,
            the model, the variables and the lazily shared M*, n*.

        Returns
        -------
        Objective
            ``A`` (k, 6+n) over the whole ζ (or (k, n_v) over the variables,
            flagged ``on_variables``), ``b`` (k,), already weighted.
        """

    def weighted(self, A: np.ndarray, b: np.ndarray, on_variables: bool = False) -> Objective:
        """``Objective(diag(w) A, diag(w) b)`` for the task's ``weight`` (as is if None)."""
        w = self.weight
        if w is None:
            return Objective(A, b, on_variables)
        if isinstance(w, np.ndarray):
            if w.shape != b.shape:
                raise DimensionError(f"{self.name}.weight", b.shape, w.shape)
            return Objective(w[:, None] * A, w * b, on_variables)
        return Objective(w * A, w * b, on_variables)

    def set_weight(self, weight: object) -> None:
        """Set :attr:`weight` (None, a number >= 0 or a vector (k,) of them)."""
        self.weight = _weights(weight, self.name)


class Task(QPTask):
    """A velocity task ``J(ξ) ζ = feedforward(t) − K e(ξ, t)`` (closed-loop inverse kinematics).

    The closed-form resolvers use :meth:`compute_jacobian` and
    :meth:`compute_target`; the hierarchical QP uses :meth:`compute_qp_objective`,
    by default ``A = J``, ``b = compute_target(conf, t, Δt)`` (times the weight).

    Attributes
    ----------
    gain
        Diagonal of the error gain K, shape (k,) [1/s].
    """

    gain: np.ndarray

    @property
    def dim(self) -> int:
        """Task dimension k."""
        return int(self.gain.shape[0])

    @abstractmethod
    def compute_error(self, conf: Configuration, t: float) -> np.ndarray:
        """Task error e (k,) at time t [s]."""

    @abstractmethod
    def compute_jacobian(self, conf: Configuration) -> np.ndarray:
        """Task Jacobian J (k, 6+n) with ė = J ζ − feedforward."""

    @abstractmethod
    def compute_feedforward(self, t: float, dt: float) -> np.ndarray:
        """Desired task velocity (k,) over the step [t, t + dt].

        ``dt = 0`` gives the instantaneous rate; ``dt > 0`` the secant rate
        ``(x_d(t + dt) − x_d(t)) / dt`` of the position-level part, so a
        discrete planner lands on the reference rather than lagging it.
        """

    def compute_target(self, conf: Configuration, t: float, dt: float = 0.0) -> np.ndarray:
        """Target velocity v = feedforward − K e, shape (k,)."""
        return self.compute_feedforward(t, dt) - self.gain * self.compute_error(conf, t)

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = J``, ``b = compute_target(conf, t, Δt)`` (times the weight)."""
        conf = step.conf
        jacobian, target = self.compute_jacobian(conf), self.compute_target(conf, step.t, step.dt)
        if self.weight is None:
            return Objective(jacobian, target)
        return self.weighted(jacobian, target)
