"""The statistics of a campaign's table: per method, and paired per pair of methods.

Per method and metric: median, IQR, 5–95 %, worst case (the largest: every
metric is better lower), over the runs that reached their end; the failure
rate; the fraction of runs within the bounds. Per pair (a, b) and metric: the
paired difference a − b on the draws both finished, its median with a
bootstrap 95 % CI (:func:`scipy.stats.bootstrap`, seeded) and the Wilcoxon
signed-rank p-value (:func:`scipy.stats.wilcoxon`). Formulas:
docs/robustness.md, *Summary*.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_json, atomic_write_text
from .table import FAILED

__all__ = ["SUMMARY_METRICS", "describe", "paired", "summarize", "write_summary"]

SUMMARY_METRICS: tuple[str, ...] = (
    "iae_pos", "iae_ori", "energy", "work", "max_thrust_demand", "max_torque_demand",
    "time_at_bound", "max_ee_error_position",
)  # fmt: skip
"""The metrics summarized (docs/model.md §12)."""

_BOOT_RESAMPLES = 2000


def _num(x: float) -> float | None:
    """JSON-ready: NaN as None."""
    return None if not math.isfinite(x) else float(x)


def describe(values: Sequence[float]) -> dict[str, float | int | None]:
    """n, median, q25, q75, iqr, p5, p95, worst (max), mean of the finite ``values``."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return dict.fromkeys(("median", "q25", "q75", "iqr", "p5", "p95", "worst", "mean")) | {
            "n": 0
        }
    q5, q25, q50, q75, q95 = np.percentile(x, [5, 25, 50, 75, 95])
    return {"n": int(x.size), "median": float(q50), "q25": float(q25), "q75": float(q75),
            "iqr": float(q75 - q25), "p5": float(q5), "p95": float(q95),
            "worst": float(x.max()), "mean": float(x.mean())}  # fmt: skip


def paired(a: Sequence[float], b: Sequence[float], seed: int = 0) -> dict[str, Any]:
    """The paired difference a − b: n, median, bootstrap 95 % CI of the median, Wilcoxon p.

    Pairs with a non-finite member are dropped. The CI is
    :func:`scipy.stats.bootstrap` (BCa, 2000 resamples, ``default_rng(seed)``)
    of the median; with fewer than 3 pairs or all differences equal it is the
    median itself (no spread). The p-value is the two-sided Wilcoxon
    signed-rank test of a zero median (None without a nonzero difference).
    """
    from scipy import stats

    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return {"n": 0, "median": None, "ci_low": None, "ci_high": None, "p_wilcoxon": None}
    med = float(np.median(d))
    if d.size < 3 or np.all(d == d[0]):
        low = high = med
    else:
        res = stats.bootstrap(
            (d,), np.median, confidence_level=0.95, n_resamples=_BOOT_RESAMPLES,
            method="BCa", rng=np.random.default_rng(seed),
        )  # fmt: skip
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if not (math.isfinite(low) and math.isfinite(high)):  # BCa degenerate: percentile
            res = stats.bootstrap(
                (d,), np.median, confidence_level=0.95, n_resamples=_BOOT_RESAMPLES,
                method="percentile", rng=np.random.default_rng(seed),
            )  # fmt: skip
            low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    p = float(stats.wilcoxon(d).pvalue) if np.any(d != 0.0) else None
    return {"n": int(d.size), "median": med, "ci_low": low, "ci_high": high, "p_wilcoxon": p}


def summarize(
    rows: Sequence[Mapping[str, Any]],
    methods: Sequence[str],
    bounds: tuple[float, float],
    seed: int = 0,
    metrics: Sequence[str] = SUMMARY_METRICS,
    pairs: Sequence[tuple[str, str]] | None = None,
) -> dict[str, Any]:
    """``summary.json``'s structure of the table ``rows`` (JSON-ready).

    ``pairs``: the pairs (a, b) of methods compared; None: every pair of ``methods``.
    """
    by = {m: [r for r in rows if r["method"] == m] for m in methods}
    out: dict[str, Any] = {"bounds": {"thrust": bounds[0], "torque": bounds[1]},
                           "metrics": list(metrics), "methods": {}, "pairs": {}}  # fmt: skip
    for m, rs in by.items():
        done = [r for r in rs if r["status"] not in FAILED]
        n = len(rs)
        out["methods"][m] = {
            "n": n,
            "failure_rate": (n - len(done)) / n if n else None,
            "within_bounds": sum(bool(r["within_bounds"]) for r in rs) / n if n else None,
            "statuses": {
                s: sum(r["status"] == s for r in rs) for s in sorted({r["status"] for r in rs})
            },
            "metrics": {k: describe([r[k] for r in done]) for k in metrics},
        }
    the_pairs = list(itertools.combinations(methods, 2)) if pairs is None else list(pairs)
    for a, b in the_pairs:
        if a not in by or b not in by:
            from ..exceptions import ParameterError

            raise ParameterError("pairs", f"({a!r}, {b!r}) is not a pair of {list(methods)}")
    for k, (a, b) in enumerate(the_pairs):
        ra = {r["index"]: r for r in by[a] if r["status"] not in FAILED}
        rb = {r["index"]: r for r in by[b] if r["status"] not in FAILED}
        common = sorted(ra.keys() & rb.keys())
        out["pairs"][f"{a} - {b}"] = {
            "a": a, "b": b,
            "metrics": {
                name: paired([ra[i][name] for i in common], [rb[i][name] for i in common],
                             seed=seed + 1000 * k + j)
                for j, name in enumerate(metrics)
            },
        }  # fmt: skip
    return _clean(out)


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    if isinstance(x, float):
        return _num(x)
    return x


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.4g}"


def markdown(summary: Mapping[str, Any]) -> str:
    """``summary.md``: a table per metric of the methods, then of the pairs."""
    b = summary["bounds"]
    lines = ["# Campaign summary", ""]
    head = f"| method | runs | failure rate | within ±{b['thrust']:g} N / ±{b['torque']:g} N·m |"
    lines += [head, "|---|---|---|---|"]
    for m, s in summary["methods"].items():
        lines.append(f"| {m} | {s['n']} | {_fmt(s['failure_rate'])} | {_fmt(s['within_bounds'])} |")
    for k in summary["metrics"]:
        lines += ["", f"## {k}", "", "| method | median | IQR | 5 % | 95 % | worst |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for m, s in summary["methods"].items():
            d = s["metrics"][k]
            lines.append(f"| {m} | {_fmt(d['median'])} | {_fmt(d['iqr'])} | {_fmt(d['p5'])} | "
                         f"{_fmt(d['p95'])} | {_fmt(d['worst'])} |")  # fmt: skip
        if summary["pairs"]:
            lines += [
                "",
                "| pair (a − b) | n | median | 95 % CI | Wilcoxon p |",
                "|---|---|---|---|---|",
            ]
            for name, p in summary["pairs"].items():
                d = p["metrics"][k]
                lines.append(
                    f"| {name} | {d['n']} | {_fmt(d['median'])} | "
                    f"[{_fmt(d['ci_low'])}, {_fmt(d['ci_high'])}] | {_fmt(d['p_wilcoxon'])} |"
                )
    return "\n".join(lines) + "\n"


def write_summary(
    root: Path,
    summary: Mapping[str, Any],
    rows: Sequence[Mapping[str, Any]],
    methods: Sequence[str],
    figures: bool = True,
) -> None:
    """``summary.json``, ``summary.md`` and (``figures``) ``figures/`` into the folder ``root``."""
    atomic_write_json(root / "summary.json", summary)
    atomic_write_text(root / "summary.md", markdown(summary))
    from .figures import remove_stale_figures, write_figures

    if not figures:
        remove_stale_figures(root / "figures")  # an earlier run's figures are not this summary's
        return
    write_figures(root / "figures", rows, methods, summary["metrics"])
