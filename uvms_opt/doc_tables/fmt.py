"""Number formatting of the generated tables (one style for every docs/ table).

Minus signs are U+2212, thousands are grouped with a space, a missing value
is an em dash.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = [
    "METRIC_DECIMALS",
    "METRIC_LABELS",
    "fixed",
    "metric",
    "pct",
    "pvalue",
    "row",
    "signed",
    "table",
]

DASH = "—"
MINUS = "\u2212"

METRIC_DECIMALS: dict[str, int] = {
    "iae_pos": 3,
    "iae_ori": 3,
    "energy": 0,
    "work": 1,
    "max_thrust": 1,
    "max_torque": 2,
    "max_thrust_demand": 1,
    "max_torque_demand": 2,
    "time_at_bound": 2,
    "max_ee_error_position": 3,
    "final_ee_error_position": 3,
}
"""Decimals each metric is shown with."""

METRIC_LABELS: dict[str, str] = {
    "iae_pos": "IAE_pos [m·s]",
    "iae_ori": "IAE_ori [rad·s]",
    "energy": "energy [N²·s]",
    "work": "work [J]",
    "max_thrust": "max \\|T\\| [N]",
    "max_torque": "max \\|τ_m\\| [N·m]",
    "max_thrust_demand": "peak thrust demand [N]",
    "max_torque_demand": "peak torque demand [N·m]",
    "time_at_bound": "at a bound [s]",
    "max_ee_error_position": "max ‖e_pos‖ [m]",
    "final_ee_error_position": "final ‖e_pos‖ [m]",
}
"""Column labels with units (docs/model.md §12)."""


def _missing(x: float | None) -> bool:
    return x is None or not math.isfinite(float(x))


def fixed(x: float | None, decimals: int) -> str:
    """``x`` with ``decimals`` decimals, thousands grouped by a space, U+2212 minus."""
    if _missing(x):
        return DASH
    assert x is not None
    s = f"{float(x):,.{decimals}f}".replace(",", " ")
    if s.startswith("-"):
        s = MINUS + s[1:]
        if set(s[1:]) <= set("0. "):  # −0.000 is 0.000
            s = s[1:]
    return s


def signed(x: float | None, decimals: int) -> str:
    """:func:`fixed` with a leading + on positive values."""
    s = fixed(x, decimals)
    if s != DASH and not s.startswith(MINUS) and set(s) - set("0. "):
        s = "+" + s
    return s


def metric(name: str, x: float | None) -> str:
    """``x`` with the decimals of metric ``name`` (:data:`METRIC_DECIMALS`; else 3)."""
    return fixed(x, METRIC_DECIMALS.get(name, 3))


def pct(x: float | None, decimals: int = 0) -> str:
    """A fraction ``x`` (0..1) as a percentage: ``35 %``."""
    return DASH if _missing(x) else fixed(100.0 * float(x), decimals) + " %"  # type: ignore[arg-type]


def pvalue(p: float | None) -> str:
    """Two significant digits; below 0.001 as ``1.9e-6``."""
    if _missing(p):
        return DASH
    assert p is not None
    if p == 0.0:
        return "0"
    if p < 1e-3:
        mant, exp = f"{p:.1e}".split("e")
        return f"{mant}e{int(exp)}"
    return f"{p:.2g}" if p < 0.1 else f"{p:.2f}"


def row(cells: Sequence[str]) -> str:
    """A Markdown table row."""
    return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table: header, rule, rows."""
    lines = [row(header), "|" + "---|" * len(header)]
    lines += [row(r) for r in rows]
    return "\n".join(lines)
