"""The named generators and the docs/ files they fill; check and rewrite all of them."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .benchmarks import bench_ab, bench_campaign, bench_runs_ab
from .blocks import Block, Generator, find_blocks, rewrite
from .campaigns import (
    campaign_bounds,
    campaign_claims,
    campaign_findings,
    campaign_methods,
    campaign_overview,
    campaign_pairs,
)
from .pareto import pareto_table
from .reliability import fuzz_interrupts
from .single_seed import (
    comparison_findings,
    comparison_metrics,
    comparison_recast,
    energy_tasks,
    holding_optimum,
    holding_sensors,
)
from .tuning import tuning_findings, tuning_report

__all__ = ["GENERATORS", "check", "doc_files", "update"]

GENERATORS: Mapping[str, Generator] = {
    f.__name__: f
    for f in (
        bench_ab,
        bench_campaign,
        bench_runs_ab,
        campaign_bounds,
        campaign_claims,
        campaign_findings,
        campaign_methods,
        campaign_overview,
        campaign_pairs,
        comparison_findings,
        comparison_metrics,
        comparison_recast,
        energy_tasks,
        holding_optimum,
        holding_sensors,
        fuzz_interrupts,
        pareto_table,
        tuning_findings,
        tuning_report,
    )
}
"""Generator name (the marker's NAME) → function(root, **args) → Markdown."""


def doc_files(root: Path) -> list[Path]:
    """The Markdown files that may hold generated blocks: README.md and docs/*.md."""
    return [p for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))] if p.is_file()]


def check(root: Path) -> list[Block]:
    """The blocks of :func:`doc_files` whose text differs from their generator's output."""
    stale: list[Block] = []
    for path in doc_files(root):
        stale += rewrite(path, GENERATORS, root)[1]
    return stale


def update(root: Path) -> list[Block]:
    """Rewrite every stale block in place; the blocks rewritten."""
    from ..io import atomic_write_text

    done: list[Block] = []
    for path in doc_files(root):
        if not find_blocks(path):
            continue
        text, stale = rewrite(path, GENERATORS, root)
        if stale:
            atomic_write_text(path, text)
            done += stale
    return done
