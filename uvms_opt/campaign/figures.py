"""A campaign's figures (matplotlib, Agg).

The distribution of each metric per method, the paired differences per pair of
methods, and each metric against each varied parameter.
"""

from __future__ import annotations

import io
import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_bytes
from .table import FAILED

__all__ = ["remove_stale_figures", "varied_columns", "write_figures"]

_PATTERNS = ("distributions.png", "paired_differences.png", "vs_*.png")
"""The names of the files :func:`write_figures` writes (nothing else is removed)."""


def remove_stale_figures(folder: Path, keep: Sequence[Path] = ()) -> list[Path]:
    """Remove the campaign figures in ``folder`` not in ``keep``; the paths removed.

    A re-run with fewer methods or fewer varied parameters writes fewer figures;
    an earlier run's ``paired_differences.png`` or ``vs_<parameter>.png`` left
    beside them would describe another campaign. Only names :func:`write_figures`
    writes are touched.
    """
    if not folder.is_dir():
        return []
    kept = {p.name for p in keep}
    removed = []
    for pattern in _PATTERNS:
        for path in sorted(folder.glob(pattern)):
            if path.name not in kept and path.is_file():
                path.unlink()
                removed.append(path)
    return removed


def varied_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The draw's columns whose value differs between draws (the varied parameters)."""
    from ..sim.metrics import METRIC_UNITS

    skip = {"index", "method", "seed", "within_bounds", "status", "message", *METRIC_UNITS}
    out = []
    for k in rows[0] if rows else ():
        if k in skip:
            continue
        v = np.array([r[k] for r in rows], dtype=float)
        if np.nanmax(v) > np.nanmin(v):
            out.append(k)
    return out


def _save(fig: Any, path: Path, close: bool = True) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    if close:
        plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def write_figures(
    folder: Path, rows: Sequence[Mapping[str, Any]], methods: Sequence[str], metrics: Sequence[str]
) -> list[Path]:
    """``distributions.png``, ``paired_differences.png``, ``vs_<parameter>.png``; their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in rows if r["status"] not in FAILED]
    paths: list[Path] = []
    n = len(metrics)
    cols = 4
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
    for ax, k in zip(axes.flat, metrics, strict=False):
        data = [[r[k] for r in done if r["method"] == m] for m in methods]
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=list(methods))
        ax.set_title(k)
        ax.tick_params(axis="x", rotation=45, labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    paths.append(folder / "distributions.png")
    _save(fig, paths[-1])

    pairs = list(itertools.combinations(methods, 2))
    if pairs:
        fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
        for ax, k in zip(axes.flat, metrics, strict=False):
            data = []
            for a, b in pairs:
                ra = {r["index"]: r[k] for r in done if r["method"] == a}
                rb = {r["index"]: r[k] for r in done if r["method"] == b}
                data.append([ra[i] - rb[i] for i in sorted(ra.keys() & rb.keys())] or [np.nan])
            ax.boxplot(data, tick_labels=[f"{a}\n− {b}" for a, b in pairs])
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_title(f"{k}: paired difference")
            ax.tick_params(axis="x", labelsize=6)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.tight_layout()
        paths.append(folder / "paired_differences.png")
        _save(fig, paths[-1])

    varied = varied_columns(rows)
    if varied:
        # one figure for every parameter, its points replaced and saved once per parameter,
        # with fixed margins: building the axes and tight_layout (which measures every tick
        # label) were about half the time of the ~20 figures (benchmarks/bench_campaign.py)
        fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
        by_method = [[r for r in done if r["method"] == m] for m in methods]
        lines = []
        for ax, k in zip(axes.flat, metrics, strict=False):
            lines.append([ax.plot([], [], ".", label=m)[0] for m in methods])
            ax.set_title(k)
        axes.flat[0].legend(fontsize=6)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.subplots_adjust(left=0.04, right=0.99, bottom=0.22 / nrows, top=1 - 0.12 / nrows,
                            wspace=0.25, hspace=0.55)  # fmt: skip
        for p in varied:
            for ax, k, ls in zip(axes.flat, metrics, lines, strict=False):
                for line, rs in zip(ls, by_method, strict=True):
                    line.set_data([r[p] for r in rs], [r[k] for r in rs])
                ax.relim()
                ax.autoscale_view()
                ax.set_xlabel(p)
            paths.append(folder / f"vs_{p}.png")
            _save(fig, paths[-1], close=False)
        plt.close(fig)
    remove_stale_figures(folder, paths)
    return paths
