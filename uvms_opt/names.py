"""Names that become file names: a scenario's ``name`` and a method's name.

A run is saved as ``<scenario>_<method>.json``; a name is therefore a name,
not a path: letters, digits and ``. _ + -``, starting with a letter or a digit,
at most :data:`MAX_NAME_LENGTH` characters. ``"../../escape"``, ``"a/b"``, an
absolute path, a NUL byte or a 300-character name is refused where the name is
read, before any computation.
"""

from __future__ import annotations

import re

from .exceptions import ParameterError

__all__ = ["MAX_NAME_LENGTH", "NAME_CHARACTERS", "check_name"]

MAX_NAME_LENGTH = 100
"""Longest scenario or method name [characters]: ``<scenario>_<method>.parquet`` then fits
the 255 bytes a file name may have on common file systems."""

NAME_CHARACTERS = "letters A-Z a-z, digits 0-9 and . _ + -, starting with a letter or a digit"
"""The accepted characters, as the error messages state them."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+\-]*")


def check_name(field: str, value: object) -> str:
    """``value`` as a name that is safe as (part of) a file name.

    Parameters
    ----------
    field
        The field the name comes from (``name``, ``method``), for the error.
    value
        The candidate name.

    Returns
    -------
    str
        ``value``, unchanged.

    Raises
    ------
    ParameterError
        ``field``: not a string, empty, longer than :data:`MAX_NAME_LENGTH`, or
        with a character outside :data:`NAME_CHARACTERS` (the first one is named).
    """
    if not isinstance(value, str) or not value:
        raise ParameterError(field, f"expected a non-empty name ({NAME_CHARACTERS}), got {value!r}")
    if len(value) > MAX_NAME_LENGTH:
        raise ParameterError(
            field, f"at most {MAX_NAME_LENGTH} characters, got {len(value)} ({value[:20]!r}...)"
        )
    if _NAME.fullmatch(value) is None:
        raise ParameterError(field, f"{value!r} is not a name: {_why(value)} ({NAME_CHARACTERS})")
    return value


def _why(value: str) -> str:
    """What makes ``value`` fail :data:`NAME_CHARACTERS`."""
    if not (value[0].isascii() and value[0].isalnum()):
        return f"it starts with {value[0]!r}"
    bad = next(c for c in value if not (c.isascii() and (c.isalnum() or c in "._+-")))
    return f"{bad!r} is not allowed"
