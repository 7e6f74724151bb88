r"""The plan of a hierarchical-planner run: a :class:`~..planner.Plan` with per-step outcomes.

:class:`HQPPlan` carries each step's status, level residuals, relaxation and
solve time; :class:`_Log` collects them during
:meth:`~.planner.HierarchicalPlanner.run`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..planner import Plan
from .solve import HQPResult

__all__ = ["HQPPlan"]


@dataclass(frozen=True, eq=False)
class HQPPlan(Plan):
    """A :class:`~..planner.Plan` of the hierarchical planner, with per-step outcomes.

    Attributes
    ----------
    statuses
        Per-step status (N,) (``"optimal"``, ``"relaxed"``, ``"infeasible"``, ``"failed: …"``,
        ``"invalid input: …"``).
    level_names
        Names of the levels, highest first.
    residuals
        Per-step level residuals (N, L).
    relaxation
        Largest slack the solver gave a hard constraint per step (N,); rows a
        limit widened are not in it (they are in ``relaxed_rows``).
    solve_time
        Backend time per step (N,) [s].
    relaxed_rows
        How many steps each hard-constraint row was relaxed or widened in.

    A plan that ran to its end with any step not ``optimal`` is ``degraded``
    (:attr:`status`, the counts in :attr:`message`; docs/model.md §11, "The
    status of a run").
    """

    statuses: np.ndarray = field(default_factory=lambda: np.array([], dtype=object))
    level_names: tuple[str, ...] = ()
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    relaxation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    relaxed_rows: dict[str, int] = field(default_factory=dict)

    def step_counts(self) -> dict[str, int]:
        """``n_steps`` and the steps ``n_relaxed``, ``n_infeasible``, ``n_failed`` (the rest)."""
        s = self.statuses.astype(str)
        relaxed, infeasible = int(np.sum(s == "relaxed")), int(np.sum(s == "infeasible"))
        failed = s.size - int(np.sum(s == "optimal")) - relaxed - infeasible
        return {"n_steps": int(s.size), "n_relaxed": relaxed, "n_infeasible": infeasible,
                "n_failed": failed}  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """Scalar metrics of the plan, with the count of each step status."""
        values, counts = np.unique(self.statuses.astype(str), return_counts=True)
        return {
            **super().summary(),
            "hqp_statuses": {str(v): int(c) for v, c in zip(values, counts, strict=True)},
            "hqp_steps": self.step_counts(),
            "relaxed_rows": dict(self.relaxed_rows),
            "max_slack": float(self.relaxation.max(initial=0.0)),
            "median_solve_time_us": float(np.median(self.solve_time) * 1e6)
            if self.solve_time.size
            else 0.0,
        }

    def columns(self) -> dict[str, np.ndarray]:
        """The plan's columns plus each level's residual and the relaxation."""
        cols = super().columns()
        for i, name in enumerate(self.level_names):
            cols[f"hqp.residual.{name}"] = self.residuals[:, i]
        cols["hqp.relaxation"] = self.relaxation
        return cols


class _Log:
    """Per-step outcomes of a run, allocated up front."""

    def __init__(self, n: int, names: tuple[str, ...]) -> None:
        self.k = 0
        self.names = names
        self.statuses = np.full(n, "", dtype=object)
        self.residuals = np.zeros((n, len(names)))
        self.relaxation = np.zeros(n)
        self.solve_time = np.zeros(n)
        self.relaxed_rows: dict[str, int] = {}

    def add(self, result: HQPResult) -> None:
        k = self.k
        if k < self.statuses.shape[0]:
            self.statuses[k] = result.status
            self.residuals[k] = [lv.residual for lv in result.levels]
            self.relaxation[k] = result.relaxation
            self.solve_time[k] = result.solve_time
            for row in dict.fromkeys(result.relaxed):
                self.relaxed_rows[row] = self.relaxed_rows.get(row, 0) + 1
        self.k = k + 1
