"""The roll task of the hierarchical QP: no roll rate (p = 0), a soft roll in weighted mode."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["RollTask"]

_ROLL_RATE = 3  # p among ζ = [u, v, w, p, q, r, q̇]


class RollTask(QPTask):
    r"""``p = 0``: one row ``e_pᵀ ζ = 0``.

    With the roll among the variables (``HQPSettings.roll = "task"``) and this
    task on top, the strict cascade meets it exactly unless the hard
    constraints forbid it, so it equals the roll removed from the variables
    at one more QP; in weighted mode it makes the roll soft (docs/model.md §8).
    """

    name = "roll"

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``A = e_pᵀ`` (1, 6+n), ``b = 0``."""
        a = np.zeros((1, step.size))
        a[0, _ROLL_RATE] = 1.0
        return Objective(a, np.zeros(1))
