"""Quadratic programs: backends by name through qpsolvers, typed results."""

from .solve import (
    DEFAULT_BACKEND,
    INVALID_INPUT,
    MAX_ENTRY,
    QPResult,
    available_backends,
    check_backend,
    check_finite,
    check_problem,
    entry_status,
    solve,
)

__all__ = [
    "DEFAULT_BACKEND",
    "INVALID_INPUT",
    "MAX_ENTRY",
    "QPResult",
    "available_backends",
    "check_backend",
    "check_finite",
    "check_problem",
    "entry_status",
    "solve",
]
