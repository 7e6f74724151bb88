r"""The limit contract: hard constraints of the hierarchical QP, linear in the velocity ζ.

A :class:`Limit` gives, for one planning step, box bounds on ζ's coordinates
and/or rows ``G ζ ≤ h`` (:class:`Constraint`). Every level of the strict
cascade keeps every limit; where they admit no ζ they are relaxed by the
smallest slacks (docs/model.md §8).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from ..tasks.step import StepContext

__all__ = ["Constraint", "Limit"]


class Constraint(NamedTuple):
    r"""Hard constraints of one step: ``lb ≤ ζ ≤ ub`` and ``G ζ ≤ h``.

    Attributes
    ----------
    lb, ub
        Box bounds (6+n,) over ζ's coordinates [m/s, rad/s] (``∓inf`` where
        unbounded), or None.
    G, h
        Rows (r, 6+n) over the whole ζ (or (r, n_v) over the step's variables
        with ``on_variables``) and their bounds (r,), or None. Scale them so
        that a unit of ``G ζ − h`` means the same across rows: the minimal
        relaxation weighs every row's slack alike.
    labels
        Names of the rows (r,) for reports (e.g. ``"T1 upper"``).
    widened
        Rows already beyond their bound at the start of the step and widened
        to it (reported like a relaxation, e.g. ``"tau_m2 upper (holding)"``).
    on_variables
        Whether ``G`` is already restricted to the variables.
    """

    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    labels: tuple[str, ...] = ()
    widened: tuple[str, ...] = ()
    on_variables: bool = False


class Limit(ABC):
    """A hard constraint of the hierarchical QP: one method, :meth:`compute_qp_inequalities`.

    Attributes
    ----------
    name
        For reports.
    """

    name: str = "limit"

    @abstractmethod
    def compute_qp_inequalities(self, step: StepContext) -> Constraint:
        r"""The limit's box bounds and rows on ζ for the step [t, t + Δt].

        Parameters
        ----------
        step
            The step's context: configuration, t [s], Δt [s], ζ_prev, δ̂,
            the model, the variables and the lazily shared M*, n*, forces.

        Returns
        -------
        Constraint
            ``lb, ub`` (6+n,) and/or ``G`` (r, 6+n), ``h`` (r,) with row labels.
            A velocity-damper limit on a quantity x with rate ``ẋ = a ζ``
            reads ``−γ (x − x_min) ≤ Δt a ζ ≤ γ (x_max − x)`` (γ ∈ (0, 1]).
        """
