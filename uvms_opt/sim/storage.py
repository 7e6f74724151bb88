"""Saving a run: the time series as Parquet, the metrics and the resolved config as JSON.

Both files are written atomically (:mod:`uvms_opt.io`). The JSON holds what is
needed to repeat the run exactly: the resolved scenario table (seed included),
the method's components and the package versions;
``uvms-opt simulate --scenario DIR/<method>.json`` repeats it.
"""

from __future__ import annotations

import io
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_bytes, atomic_write_json
from .metrics import METRIC_UNITS, metrics
from .result import SimulationResult

__all__ = ["package_versions", "parquet_bytes", "read_parquet", "run_record", "save_run"]

_PACKAGES = ("uvms-opt", "numpy", "scipy", "numba", "qpsolvers", "control", "cvxpy", "pyarrow")


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def parquet_bytes(columns: dict[str, np.ndarray], metadata: dict[str, str]) -> bytes:
    """A Parquet file of named 1-D columns, in memory."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {k: pa.array(v.astype(str) if v.dtype == object else v) for k, v in columns.items()}
    tbl = pa.table(arrays).replace_schema_metadata(metadata)
    buf = io.BytesIO()
    pq.write_table(tbl, buf, compression="zstd")
    return buf.getvalue()


def read_parquet(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a saved run's Parquet file."""
    import pyarrow.parquet as pq

    tbl = pq.read_table(path)
    return {name: tbl.column(name).to_numpy() for name in tbl.column_names}


def run_record(result: SimulationResult) -> dict[str, Any]:
    """The JSON record of a run: metrics with units, status, config, versions."""
    return {
        "method": result.method,
        "scenario": result.scenario,
        "status": result.status,
        "message": result.message,
        "metrics": metrics(result),
        "units": METRIC_UNITS,
        "allocation_status": _counts(result.allocation_status),
        "planner_status": _counts(result.planner_status),
        **result.config,
        "versions": package_versions(),
    }


def _counts(status: np.ndarray) -> dict[str, int]:
    names, counts = np.unique(status.astype(str), return_counts=True)
    return {str(n): int(c) for n, c in zip(names, counts, strict=True)}


def save_run(result: SimulationResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``<method>.parquet`` and ``<method>.json`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    record = run_record(result)
    meta = {"method": result.method, "scenario": result.scenario, "status": result.status}
    data = parquet_bytes(result.columns(), meta)
    stem = f"{result.scenario}_{result.method}"
    pq_path = atomic_write_bytes(out / f"{stem}.parquet", data)
    js_path = atomic_write_json(out / f"{stem}.json", record)
    return pq_path, js_path
