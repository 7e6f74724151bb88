"""Robustness campaigns: every method on the same seeded draws of the conditions.

:func:`run_campaign` runs them (locally or on dask.distributed, resumably)
and returns a :class:`CampaignResult`: the table (one row per draw and
method) and its summary. The draws: :mod:`~.draws`; docs/robustness.md.
"""

from .draws import (
    VARIABLES,
    Distribution,
    Draw,
    Variable,
    draw,
    draws,
    parse_distribution,
    parse_vary,
)
from .executors import DaskExecutor, Executor, LocalExecutor, SerialExecutor, executor_for
from .runner import CampaignResult, run_campaign, run_task
from .settings import SECTIONS, load_settings, method_of, validate_settings
from .summary import SUMMARY_METRICS, describe, paired, summarize
from .table import read_table

__all__ = [
    "SECTIONS",
    "SUMMARY_METRICS",
    "VARIABLES",
    "CampaignResult",
    "DaskExecutor",
    "Distribution",
    "Draw",
    "Executor",
    "LocalExecutor",
    "SerialExecutor",
    "Variable",
    "describe",
    "draw",
    "draws",
    "executor_for",
    "load_settings",
    "method_of",
    "paired",
    "parse_distribution",
    "parse_vary",
    "read_table",
    "run_campaign",
    "run_task",
    "summarize",
    "validate_settings",
]
