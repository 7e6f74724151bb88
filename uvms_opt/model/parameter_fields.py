"""Checked reading of the parameter file's fields: tables, numbers in ranges, vectors.

Each reader raises :class:`~uvms_opt.exceptions.ParameterError` naming the
dotted field (``vehicle.inertia[2]``) and the accepted range; shared by the
parameter records (:mod:`.parameter_types`) and the file's parser
(:mod:`.parameters`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

import numpy as np

from ..exceptions import ParameterError

__all__: list[str] = []


def _get(d: Mapping[str, Any], key: str, path: str) -> Any:
    if not isinstance(d, Mapping):
        raise ParameterError(path, f"expected a table, got {type(d).__name__}")
    if key not in d:
        raise ParameterError(f"{path}.{key}" if path else key, "missing field")
    return d[key]


def _number(
    value: Any,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, f"expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    below = x <= low if low_open else x < low
    if below or x > high:
        lo = "(" if low_open else "["
        raise ParameterError(name, f"must lie in {lo}{low}, {high}], got {x}")
    return x


def _vector(value: Any, name: str, size: int) -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != size:
        raise ParameterError(name, f"expected a list of {size} numbers, got {value!r}")
    out = np.array([_number(v, f"{name}[{i}]") for i, v in enumerate(value)], dtype=float)
    out.setflags(write=False)
    return out


def _coefficients(cls: type, d: Mapping[str, Any], path: str) -> Any:
    kwargs = {f.name: _number(_get(d, f.name, path), f"{path}.{f.name}") for f in fields(cls)}
    return cls(**kwargs)
