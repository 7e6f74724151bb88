"""Quadratic programs: backends by name through qpsolvers, typed results."""

from .solve import (
    DEFAULT_BACKEND,
    QPResult,
    available_backends,
    check_backend,
    check_problem,
    solve,
)

__all__ = [
    "DEFAULT_BACKEND",
    "QPResult",
    "available_backends",
    "check_backend",
    "check_problem",
    "solve",
]
