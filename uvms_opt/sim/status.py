"""A run's status from what happened in it: ``ok``, ``degraded`` (with counts) or ``diverged``.

A run that reached its end is ``degraded`` when any planner step was relaxed,
infeasible or failed, any allocation failed (its command was a fallback), the
true end-effector position error exceeded the scenario's ``ee_error_limit``,
or more than the scenario's ``max_saturated_fraction`` of its periods were
*saturated* (docs/model.md §11, "The status of a run"). The counts go into
the result (:attr:`~.result.SimulationResult.health`) and the saved record.

**Saturated period.** An allocation that succeeded with a bound active
(status ``"saturated"``: the pseudo-inverse clipped a command, or a bound of
the QP allocator — range, margin, rate, stuck value — is active at its
solution) *and* left the command unrealized: the residual on the actuated
rows exceeds :data:`SATURATION_TOLERANCE` of the command,
``‖u_c − τ‖ > 0.01 ‖u_c‖`` (both on the rows B actuates; τ = B F_td as
commanded). A bound active at no cost to the command is the allocator doing
its job; a command that cannot be realized most of the time is not health,
even when the error stays within its limit (docs/reliability.md, "Honest
status", has the shipped runs' fractions behind the default).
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
    "MAX_SATURATED_FRACTION",
    "PLANNER_OK",
    "SATURATION_TOLERANCE",
    "RunHealth",
    "assess",
    "assess_run",
    "check_limits",
    "ee_error_limit",
    "max_saturated_fraction",
    "saturated_periods",
]

EE_ERROR_LIMIT = 0.5
"""Default ``ee_error_limit`` [m]: the largest ‖p_E − p_Ed‖ of a run that still tracks its
path (the shipped runs' errors against it: docs/model.md §11)."""

EE_ERROR_LIMIT_RANGE = (1e-6, 1e3)
"""Accepted ``ee_error_limit`` [m]."""

PLANNER_OK = ("ok", "optimal")
"""Planner step statuses that are clean; ``relaxed`` is counted apart, anything else failed."""

ALLOCATION_OK = ("ok", "saturated")
"""Allocation statuses that did not fail (``saturated`` periods are counted apart)."""

MAX_SATURATED_FRACTION = 0.75
"""Default ``max_saturated_fraction``: the largest share of saturated periods of a run
that is still ``ok``. The shipped runs have 0 (line, circle) to 0.60 (fault, QP
allocation); a run saturated in every period has 1 (docs/reliability.md, "Honest status")."""

MAX_SATURATED_FRACTION_RANGE = (0.0, 1.0)
"""Accepted ``max_saturated_fraction`` (1: saturation never degrades a run)."""

SATURATION_TOLERANCE = 0.01
"""A ``saturated`` allocation whose residual ‖u_c − τ‖ exceeds this fraction of ‖u_c‖
(actuated rows) is a saturated period."""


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


def max_saturated_fraction(table: Mapping[str, Any]) -> float:
    """The scenario's ``max_saturated_fraction`` (default :data:`MAX_SATURATED_FRACTION`).

    Raises
    ------
    ParameterError
        Field ``scenario.max_saturated_fraction``: not a number in [0, 1].
    """
    if "max_saturated_fraction" not in table:
        return MAX_SATURATED_FRACTION
    return number(table, "max_saturated_fraction", *MAX_SATURATED_FRACTION_RANGE, "scenario")


def saturated_periods(
    allocation_status: np.ndarray,
    u_c: np.ndarray,
    tau: np.ndarray,
    actuated: np.ndarray | None = None,
    tolerance: float = SATURATION_TOLERANCE,
) -> np.ndarray:
    """Which periods were saturated (module docstring): a mask (N,) bool.

    Parameters
    ----------
    allocation_status
        Per-period allocation status (N,) str.
    u_c, tau
        The command and the generalized force the allocation realizes, B F_td
        (N, 6+n) [N, N·m].
    actuated
        The rows B actuates (6+n,) bool (``ThrusterModel.actuated``); None:
        the rows where τ is non-zero in some period.
    tolerance
        Relative residual above which a ``saturated`` allocation counts.
    """
    status = np.asarray(allocation_status).astype(str)
    u = np.asarray(u_c, dtype=float)
    t = np.asarray(tau, dtype=float)
    if status.size == 0:
        return np.zeros(0, dtype=bool)
    rows = np.any(t != 0.0, axis=0) if actuated is None else np.asarray(actuated, dtype=bool)
    residual = np.linalg.norm((u - t)[:, rows], axis=1)
    command = np.linalg.norm(u[:, rows], axis=1)
    with np.errstate(invalid="ignore"):
        unrealized = ~(residual <= tolerance * command)  # NaN counts as unrealized
    return (status == "saturated") & unrealized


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
    n_allocation_saturated
        Saturated periods (module docstring: a bound active and the command
        not realized).
    max_saturated_fraction
        The largest share of saturated periods that is not ``degraded``.
    """

    n_steps: int
    n_planner_relaxed: int
    n_planner_infeasible: int
    n_planner_failed: int
    n_allocation_failed: int
    max_ee_error_position: float
    ee_error_limit: float
    n_allocation_saturated: int = 0
    max_saturated_fraction: float = MAX_SATURATED_FRACTION

    @property
    def saturated_fraction(self) -> float:
        """Share of the periods that were saturated (0 for no period)."""
        return self.n_allocation_saturated / self.n_steps if self.n_steps else 0.0

    @property
    def saturation_exceeded(self) -> bool:
        """True if more than ``max_saturated_fraction`` of the periods were saturated."""
        return self.saturated_fraction > self.max_saturated_fraction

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
        return any(counts) or self.error_exceeded or self.saturation_exceeded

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
        if self.saturation_exceeded:
            parts.append(
                f"{self.n_allocation_saturated} of {n} periods saturated "
                f"({self.saturated_fraction:.3g} > max_saturated_fraction "
                f"{self.max_saturated_fraction:g})"
            )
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
    saturated: np.ndarray | None = None,
    saturated_limit: float = MAX_SATURATED_FRACTION,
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
    saturated
        Per-period saturated mask (N,) bool (:func:`saturated_periods`); None:
        none counted (:func:`assess_run` counts them from a result).
    saturated_limit
        ``max_saturated_fraction``.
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
        n_allocation_saturated=0 if saturated is None else int(np.count_nonzero(saturated)),
        max_saturated_fraction=float(saturated_limit),
    )


def assess_run(
    result: Any, table: Mapping[str, Any], actuated: np.ndarray | None = None
) -> RunHealth:
    """:func:`assess` on a :class:`~.result.SimulationResult`, with the scenario's limits.

    Parameters
    ----------
    result
        The run (its statuses, ``u_c``, ``tau_applied``, ``ee_error_position``).
    table
        The scenario table (``ee_error_limit``, ``max_saturated_fraction``).
    actuated
        The rows B actuates (6+n,) bool; None: as :func:`saturated_periods`.
    """
    saturated = saturated_periods(
        result.allocation_status, result.u_c, result.tau_applied, actuated
    )
    return assess(
        result.planner_status, result.allocation_status, result.ee_error_position,
        ee_error_limit(table), saturated, max_saturated_fraction(table),
    )  # fmt: skip


def check_limits(table: Mapping[str, Any]) -> None:
    """Check the scenario's status limits before any work (ParameterError naming the key)."""
    ee_error_limit(table)
    max_saturated_fraction(table)
