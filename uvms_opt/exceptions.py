"""Exceptions of uvms_opt, all rooted in :class:`UvmsError`.

Subclasses derive from the built-in exception whose meaning matches, so
``except ValueError`` still catches a bad parameter.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "ConfigError",
    "DimensionError",
    "ParameterError",
    "SolverNotAvailable",
    "UvmsError",
]


class UvmsError(Exception):
    """Base class of every error raised by uvms_opt."""


class ParameterError(UvmsError, ValueError):
    """A model or scenario parameter is missing, malformed or out of range.

    Parameters
    ----------
    field
        Dotted name of the offending field, e.g. ``"vehicle.mass"``.
    message
        What is wrong and the accepted range.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


class ArgumentTypeError(ParameterError, TypeError):
    """An argument is of the wrong type (``except TypeError`` catches it too)."""


class ConfigError(ParameterError):
    """A configuration file cannot be read or does not match its schema."""


class DimensionError(UvmsError, ValueError):
    """An array argument has the wrong shape.

    Parameters
    ----------
    name
        Argument name.
    expected
        The accepted shape, e.g. ``(9,)``.
    actual
        The shape received.
    """

    def __init__(self, name: str, expected: tuple[int, ...], actual: tuple[int, ...]) -> None:
        self.name = name
        self.expected = expected
        self.actual = actual
        super().__init__(f"{name}: expected shape {expected}, got {actual}")


class SolverNotAvailable(ParameterError):
    """A QP backend asked for by name is not installed; the message lists those that are."""
