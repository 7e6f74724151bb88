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

__all__ = ["Configuration", "Objective", "QPTask", "Task", "apply_weight", "check_weight"]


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


def check_weight(weight: object, field: str) -> np.ndarray | float | None:
    """A task weight, validated: None, a finite scalar > 0 or a vector (k,) of them.

    Parameters
    ----------
    weight
        The value to check.
    field
        The name errors give it (e.g. ``"end_effector.weight"``).

    Returns
    -------
    numpy.ndarray or float or None
        A float, a read-only float vector (k,), or None.

    Raises
    ------
    ParameterError
        Not a number, not finite, not > 0, or more than one dimension.
    """
    if weight is None:
        return None
    try:
        w = np.array(weight, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            field, f"expected None, a number > 0 or a vector (k,) of them, got {weight!r}"
        ) from None
    if w.ndim > 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ParameterError(field, "expected None, a finite number > 0 or a vector (k,) of "
                                    f"them, got {weight!r}")  # fmt: skip
    if w.ndim == 0:
        return float(w)
    w.setflags(write=False)
    return w


def apply_weight(
    weight: np.ndarray | float, A: np.ndarray, b: np.ndarray, field: str
) -> tuple[np.ndarray, np.ndarray]:
    """``(diag(w) A, diag(w) b)`` for a checked weight (:func:`check_weight`).

    The planner applies every task's weight here, once (the tasks return
    unweighted objectives).

    Raises
    ------
    DimensionError
        A vector weight whose length is not the number of rows k of ``b``.
    """
    if isinstance(weight, np.ndarray):
        if weight.shape != b.shape:
            raise DimensionError(field, b.shape, weight.shape)
        return weight[:, None] * A, weight * b
    return weight * A, weight * b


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
        None, a scalar or a vector (k,) of row weights ``w`` (finite, > 0):
        the planner makes the objective ``½‖diag(w)(A ζ − b)‖²``, for every
        task alike (:func:`apply_weight`); :meth:`compute_qp_objective`
        returns it unweighted.
    """

    name: str = "task"
    _weight: np.ndarray | float | None = None

    @property
    def weight(self) -> np.ndarray | float | None:
        """Row weights: None, a scalar > 0 or a vector (k,); validated when set."""
        return self._weight

    @weight.setter
    def weight(self, value: object) -> None:
        self._weight = check_weight(value, f"{self.name}.weight")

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
            flagged ``on_variables``), ``b`` (k,), unweighted: the planner
            applies :attr:`weight`.
        """

    def set_weight(self, weight: object) -> None:
        """Set :attr:`weight` (None, a finite number > 0 or a vector (k,) of them)."""
        self.weight = weight


class Task(QPTask):
    """A velocity task ``J(ξ) ζ = feedforward(t) − K e(ξ, t)`` (closed-loop inverse kinematics).

    The closed-form resolvers use :meth:`compute_jacobian` and
    :meth:`compute_target`; the hierarchical QP uses :meth:`compute_qp_objective`,
    by default ``A = J``, ``b = compute_target(conf, t, Δt)``.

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
        """Target velocity v = feedforward − K e, shape (k,).

        Raises
        ------
        DimensionError, ParameterError
            ``gain``, :meth:`compute_error` or :meth:`compute_feedforward` not
            of one shape (k,).
        """
        ff = self.compute_feedforward(t, dt)
        e = self.compute_error(conf, t)
        gain = self.gain
        try:
            if ff.shape == e.shape == gain.shape:
                return ff - gain * e
        except AttributeError:
            pass
        raise target_error(self, ff, e)

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = J``, ``b = compute_target(conf, t, Δt)``."""
        conf = step.conf
        return Objective(self.compute_jacobian(conf), self.compute_target(conf, step.t, step.dt))


def _shape(value: object) -> str:
    """What a returned value is, for an error message."""
    if isinstance(value, np.ndarray):
        return f"shape {value.shape}"
    return f"a {type(value).__name__}"


def target_error(task: Task, ff: object, e: object, where: str = "") -> ParameterError:
    """The error naming which of gain, error, feedforward is not (k,)."""
    name = where or type(task).__name__
    gain = getattr(task, "gain", None)
    if not isinstance(gain, np.ndarray) or gain.ndim != 1:
        return ParameterError(f"{name}.gain", f"expected an array (k,), got {_shape(gain)}")
    k = gain.shape[0]
    for method, value in (("compute_error", e), ("compute_feedforward", ff)):
        if not isinstance(value, np.ndarray) or value.shape != (k,):
            return ParameterError(f"{name}.{method}", f"expected an array of shape ({k},) like "
                                                      f"gain, got {_shape(value)}")  # fmt: skip
    return ParameterError(f"{name}.compute_target", "could not compute feedforward − K e")
