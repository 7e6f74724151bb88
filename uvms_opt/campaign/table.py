"""The campaign's table: one row per (draw, method), the same in memory and in the Parquet file.

Columns (docs/robustness.md, *The table*): ``index``, ``method``, ``seed``;
the draw's values (:class:`~.draws.Draw`); every metric of docs/model.md §12
(:data:`~uvms_opt.sim.metrics.METRIC_UNITS`; NaN for a run that raised);
``within_bounds``; ``status``, ``message``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..io import atomic_write_bytes
from ..sim.metrics import METRIC_UNITS
from .draws import Draw

__all__ = ["FAILED", "ROW_FIXED", "arrow_table", "make_row", "read_table", "write_table"]

ROW_FIXED = ("index", "method", "seed")
"""The leading columns; then the draw's values, the metrics, ``within_bounds``, ``status``,
``message``."""

FAILED = ("failed", "diverged")
"""Statuses of a run that did not reach its end (counted as failures)."""


def make_row(draw: Draw, outcome: Mapping[str, Any], bounds: tuple[float, float]) -> dict[str, Any]:
    """The row of one run: ``outcome`` of :func:`~.runner.run_task` on ``draw``.

    ``within_bounds``: the run reached its end and its demand B⁺u_c stayed
    within ``bounds`` = (thrust [N], joint torque [N·m]).
    """
    m = outcome["metrics"]
    status = str(outcome["status"])
    within = (
        status not in FAILED
        and m["max_thrust_demand"] <= bounds[0]
        and m["max_torque_demand"] <= bounds[1]
    )
    row: dict[str, Any] = {"index": int(draw.index), "method": str(outcome["method"]),
                           "seed": int(draw.seed)}  # fmt: skip
    row.update({k: float(v) for k, v in draw.values.items()})
    row.update({k: float(m.get(k, math.nan)) for k in METRIC_UNITS})
    row["within_bounds"] = bool(within)
    row["status"] = status
    row["message"] = str(outcome["message"])
    return row


def arrow_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    """The rows as a :class:`pyarrow.Table` (columns in the rows' key order)."""
    import pyarrow as pa

    if not rows:
        return pa.table({})
    names = list(rows[0])
    return pa.table({n: [r[n] for r in rows] for n in names})


def write_table(path: str | Path, table: Any) -> Path:
    """``table`` to ``path`` as Parquet (zstd), atomically."""
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    return atomic_write_bytes(path, buf.getvalue())


def read_table(path: str | Path) -> Any:
    """A campaign's ``table.parquet`` as a :class:`pyarrow.Table`."""
    import pyarrow.parquet as pq

    return pq.read_table(path)
