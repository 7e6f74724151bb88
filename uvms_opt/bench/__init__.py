"""Benchmark utilities: machine description and per-call timing."""

from .report import save_record, save_results
from .timing import Timing, machine_info, pin_to_one_core, time_callable

__all__ = [
    "Timing",
    "machine_info",
    "pin_to_one_core",
    "save_record",
    "save_results",
    "time_callable",
]
