"""A run's status from what happened in it: ``ok``, ``degraded`` (with counts) or ``diverged``.

A run that reached its end is ``degraded`` when any planner step was relaxed,
infeasible or failed, any allocation failed (its command was a fallback), or
the true end-effector position error exceeded the scenario's
``ee_error_limit`` (docs/model.md §11, "The status of a run"). The counts go
into the result (:attr:`~.result.SimulationResult.health`) and the saved record.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..validation import number

__all__ = [
    "ALLOCATION_OK",
    "EE_ERROR_LIMIT",
    "PLANNER_OK",
    "RunHealth",
    "assess",
    "ee_error_limit",
]

EE_ERROR_LIMIT = 0.5
"""Default ``ee_error_limit`` [m]: the largest ‖p_E − p_Ed‖ of a run that still tracks its
path (the shipped runs' errors against it: docs/model.md §11)."""

EE_ERROR_LIMIT_RANGE = (1e-6, 1e3)
"""Accepted ``ee_error_limit`` [m]."""

PLANNER_OK = ("ok", "optimal")
"""Planner step statuses that are clean; ``relaxed`` is counted apart, anything else failed."""

ALLOCATION_OK = ("ok", "saturated")
"""Allocation statuses that are clean (a bound active is the allocator doing its job)."""


def ee_error_limit(table: Mapping[str, Any]) -> float:
    """The scenario's ``ee_error_limit`` [m] (default :data:`EE_ERROR_LIMIT`), validated.

    Raises
    ------
    ParameterError
        Field ``scenario.ee_error_limit``: not a number in :data:`EE_ERROR_LIMIT_RANGE`.
    """
    if "ee_error_limit" not in table:
        return EE_ERROR_LIMIT
    return number(table, "ee_error_limit", *EE_ERROR_LIMIT_RANGE, "scenario")


@dataclass(frozen=True)
class RunHealth:
    """What went wrong in a run, counted.

    Attributes
    ----------
    n_steps
        Periods recorded.
    n_planner_relaxed
        Planner steps solved on relaxed hard constraints (status ``relaxed``).
    n_planner_infeasible
        Planner steps reported ``infeasible``.
    n_planner_failed
        Other failed planner steps (``failed: …``, ``invalid input: …``, a diverged plan).
    n_allocation_failed
        Periods whose allocation failed (infeasible, solver failure, invalid
        input): the command sent was the allocator's fallback.
    max_ee_error_position
        max ‖p_E − p_Ed‖ over the run [m] (NaN if no sample).
    ee_error_limit
        The limit it is held to [m].
    """

    n_steps: int
    n_planner_relaxed: int
    n_planner_infeasible: int
    n_planner_failed: int
    n_allocation_failed: int
    max_ee_error_position: float
    ee_error_limit: float

    @property
    def error_exceeded(self) -> bool:
        """True if the end-effector position error exceeded the limit (or was not finite)."""
        e = self.max_ee_error_position
        return self.n_steps > 0 and not e <= self.ee_error_limit

    @property
    def degraded(self) -> bool:
        """True if anything above makes the run ``degraded``."""
        counts = (
            self.n_planner_relaxed, self.n_planner_infeasible, self.n_planner_failed,
            self.n_allocation_failed,
        )  # fmt: skip
        return any(counts) or self.error_exceeded

    @property
    def message(self) -> str:
        """One line: what degraded the run, with counts (empty if nothing did)."""
        n = self.n_steps
        parts = [
            f"{count} of {n} {what}"
            for count, what in (
                (self.n_planner_relaxed, "planner steps relaxed"),
                (self.n_planner_infeasible, "planner steps infeasible"),
                (self.n_planner_failed, "planner steps failed"),
                (self.n_allocation_failed, "allocations failed"),
            )
            if count
        ]
        if self.error_exceeded:
            parts.append(
                f"max |p_E - p_Ed| {self.max_ee_error_position:.3g} m > "
                f"ee_error_limit {self.ee_error_limit:g} m"
            )
        return "; ".join(parts)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        d = asdict(self)
        if not np.isfinite(d["max_ee_error_position"]):
            d["max_ee_error_position"] = None
        return d


def assess(
    planner_status: np.ndarray,
    allocation_status: np.ndarray,
    ee_error_position: np.ndarray,
    limit: float = EE_ERROR_LIMIT,
) -> RunHealth:
    """Count what went wrong in a run's per-period records.

    Parameters
    ----------
    planner_status, allocation_status
        Per-period statuses (N,) str.
    ee_error_position
        ‖p_E − p_Ed‖ per sample (N,) [m].
    limit
        ``ee_error_limit`` [m].
    """
    planner = np.asarray(planner_status).astype(str)
    alloc = np.asarray(allocation_status).astype(str)
    error = np.asarray(ee_error_position, dtype=float)
    relaxed = int(np.count_nonzero(planner == "relaxed"))
    infeasible = int(np.count_nonzero(planner == "infeasible"))
    clean = int(np.count_nonzero(np.isin(planner, PLANNER_OK)))
    failed = planner.size - clean - relaxed - infeasible
    alloc_failed = alloc.size - int(np.count_nonzero(np.isin(alloc, ALLOCATION_OK)))
    if error.size == 0:
        worst = float("nan")
    elif np.isnan(error).any():
        worst = float("inf")  # a non-finite error is not within any limit
    else:
        worst = float(error.max())
    return RunHealth(
        n_steps=int(planner.size),
        n_planner_relaxed=relaxed,
        n_planner_infeasible=infeasible,
        n_planner_failed=int(failed),
        n_allocation_failed=int(alloc_failed),
        max_ee_error_position=worst,
        ee_error_limit=float(limit),
    )
