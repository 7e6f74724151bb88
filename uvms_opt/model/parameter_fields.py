"""A checked number for the parameter records' methods (payload, uncertainty).

:func:`_number` raises :class:`~uvms_opt.exceptions.ParameterError` naming the
field and the accepted range; the file itself is checked against its schema
(:mod:`.parameter_schema`).
"""

from __future__ import annotations

import math
from typing import Any

from ..exceptions import ParameterError

__all__: list[str] = []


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
