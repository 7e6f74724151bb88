"""Validation of configuration tables: numbers, vectors and choices with the field named.

Every error is a :class:`~uvms_opt.exceptions.ParameterError` whose message
starts with the dotted path of the field (``controller.k1``) and states the
accepted range, so that the CLI can print it as one line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .exceptions import DimensionError, ParameterError

__all__ = ["choice", "flag", "gain_vector", "merge_tables", "number", "table", "vector"]


def table(d: Mapping[str, Any], key: str, path: str = "") -> Mapping[str, Any]:
    """The sub-table ``d[key]``; missing or not a table is an error naming ``path.key``."""
    name = f"{path}.{key}" if path else key
    v = d.get(key)
    if not isinstance(v, Mapping):
        raise ParameterError(name, "missing table" if v is None else f"expected a table, got {v!r}")
    return v


def number(d: Mapping[str, Any], key: str, low: float, high: float, path: str) -> float:
    """``d[key]`` as a finite float in [low, high]."""
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ParameterError(f"{path}.{key}", f"expected a number in [{low}, {high}], got {v!r}")
    if not low <= v <= high:
        raise ParameterError(f"{path}.{key}", f"must lie in [{low}, {high}], got {v}")
    return float(v)


def vector(
    d: Mapping[str, Any], key: str, n: int, low: float, high: float, path: str
) -> np.ndarray:
    """``d[key]`` as a list of n numbers in [low, high], shape (n,); a scalar is broadcast."""
    v = d.get(key)
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = [v] * n
    if not isinstance(v, list) or len(v) != n:
        raise ParameterError(f"{path}.{key}", f"expected a list of {n} numbers, got {v!r}")
    return np.array([number({key: x}, key, low, high, path) for x in v])


def choice(d: Mapping[str, Any], key: str, choices: tuple[str, ...], path: str) -> str:
    """``d[key]`` as one of ``choices``."""
    v = d.get(key)
    if v not in choices:
        raise ParameterError(f"{path}.{key}", f"expected one of {list(choices)}, got {v!r}")
    return str(v)


def flag(d: Mapping[str, Any], key: str, path: str) -> bool:
    """``d[key]`` as a boolean (TOML ``true``/``false``)."""
    v = d.get(key)
    if not isinstance(v, bool):
        raise ParameterError(f"{path}.{key}", f"expected true or false, got {v!r}")
    return v


def merge_tables(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` merged over it, sub-tables recursively (new dicts)."""
    out = dict(base)
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_tables(out[key], value)
        else:
            out[key] = value
    return out


def gain_vector(value: object, size: int, name: str) -> np.ndarray:
    """A read-only gain diagonal (size,) from a scalar (broadcast) or a vector, finite and ≥ 0."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected numbers, got {value!r}") from None
    g = np.full(size, float(a)) if a.ndim == 0 else a.copy()
    if g.shape != (size,):
        raise DimensionError(name, (size,), g.shape)
    if not (np.isfinite(g).all() and (g >= 0.0).all()):
        raise ParameterError(name, f"gains must be finite and >= 0, got {g.tolist()}")
    g.setflags(write=False)
    return g
