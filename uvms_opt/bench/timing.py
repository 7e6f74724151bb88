"""Per-call timing with the machine recorded.

Benchmarks report medians and 99th percentiles of single calls; they never
assert on time (tests check behaviour, benchmarks measure speed).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from importlib import metadata
from typing import Any

import numpy as np

__all__ = ["Timing", "machine_info", "pin_to_one_core", "time_callable"]

_PACKAGES = (
    "uvms-opt",
    "numpy",
    "scipy",
    "numba",
    "qpsolvers",
    "daqp",
    "osqp",
    "proxsuite",
    "control",
    "cvxpy",
)


@dataclass(frozen=True)
class Timing:
    """Timing of one callable.

    Attributes
    ----------
    name
        What was timed.
    median_us, p99_us, min_us
        Per-call wall time [µs].
    calls
        Number of timed calls.
    """

    name: str
    median_us: float
    p99_us: float
    min_us: float
    calls: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return asdict(self)


def pin_to_one_core(core: int = 0) -> bool:
    """Restrict this process to one CPU core (Linux); True if it worked."""
    try:
        os.sched_setaffinity(0, {core})
    except (AttributeError, OSError):
        return False
    return True


def time_callable(
    name: str, fn: Callable[[], object], calls: int = 5000, warmup: int = 200
) -> Timing:
    """Time ``calls`` single calls of ``fn`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    samples = np.empty(calls)
    clock = time.perf_counter_ns
    for i in range(calls):
        t0 = clock()
        fn()
        samples[i] = clock() - t0
    samples *= 1e-3
    return Timing(
        name=name,
        median_us=float(np.median(samples)),
        p99_us=float(np.percentile(samples, 99)),
        min_us=float(samples.min()),
        calls=calls,
    )


def machine_info() -> dict[str, Any]:
    """CPU model, core counts, Python and library versions of this machine."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    versions: dict[str, str | None] = {}
    for pkg in _PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 1
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "versions": versions,
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
    }
