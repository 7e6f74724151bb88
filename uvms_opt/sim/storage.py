"""Saving a run: the time series as Parquet, the metrics and the resolved config as JSON.

Both files are written atomically (:mod:`uvms_opt.io`), under names made of
the scenario's and the method's names (:func:`~uvms_opt.names.check_name`),
proven to lie inside the folder given. The JSON holds what is needed to
repeat the run exactly: the resolved scenario table (seed included), the
method's components and the package versions, beside the status and its
counts; ``uvms-opt simulate --scenario DIR/<method>.json`` repeats it.
"""

from __future__ import annotations

import io
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..io import atomic_write_bytes, atomic_write_json
from ..names import check_name
from ..outputs import inside
from .metrics import METRIC_UNITS, metrics
from .result import SimulationResult
from .scenario import Scenario
from .status import assess_run

__all__ = [
    "package_versions",
    "parquet_bytes",
    "read_parquet",
    "run_files",
    "run_record",
    "save_run",
]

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
    """The JSON record of a run: metrics with units, status and its counts, config, versions.

    ``health`` holds the counts behind the status (:class:`~.status.RunHealth`:
    ``n_planner_relaxed``, ``n_planner_infeasible``, ``n_planner_failed``,
    ``n_allocation_failed``, ``max_ee_error_position``, ``ee_error_limit``,
    ``n_allocation_saturated``, ``max_saturated_fraction``).
    """
    health = result.health
    if health is None:  # a result not recorded by the loop: counted here
        health = assess_run(result, result.config.get("scenario", {}))
    return {
        "method": result.method,
        "scenario": result.scenario,
        "status": result.status,
        "message": result.message,
        "health": health.as_dict(),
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


def run_files(scenario: str | Scenario, method: str) -> tuple[str, str]:
    """The file names of a saved run: ``<scenario>_<method>.parquet`` and ``.json``.

    Raises
    ------
    ParameterError
        Field ``name`` or ``method``: not a name (:func:`~uvms_opt.names.check_name`).
    """
    sc = check_name("name", scenario.name if isinstance(scenario, Scenario) else scenario)
    stem = f"{sc}_{check_name('method', method)}"
    return f"{stem}.parquet", f"{stem}.json"


def save_run(result: SimulationResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``<scenario>_<method>.parquet`` and ``.json`` into ``out_dir``; return their paths.

    Raises
    ------
    ParameterError
        The scenario's or the method's name is not a name (nothing is written).
    ConfigError
        Field ``out``: a file would land outside ``out_dir``, ``out_dir`` (or
        a parent) is a file, or the files cannot be written (nothing is
        written if the folder is unusable).
    """
    pq_name, js_name = run_files(result.scenario, result.method)
    pq_path, js_path = inside(out_dir, pq_name), inside(out_dir, js_name)
    folder = pq_path.parent
    for parent in (folder, *folder.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError("out", f"{parent} is a file, not a folder: give a folder")
            break
    record = run_record(result)
    meta = {"method": result.method, "scenario": result.scenario, "status": result.status}
    data = parquet_bytes(result.columns(), meta)
    try:
        atomic_write_bytes(pq_path, data)
        atomic_write_json(js_path, record)
    except OSError as exc:
        raise ConfigError("out", f"cannot write {exc.filename or folder}: {exc.strerror}") from None
    return pq_path, js_path
