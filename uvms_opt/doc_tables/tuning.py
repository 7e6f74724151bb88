"""Generator of the tuning tables: the record ``analysis/tune_methods.py`` writes.

``docs/data/tuning/<scenario>.json`` holds every tuned setting's training summary,
the chosen setting of each method family and the budget; :func:`render_tuning`
turns it into the two tables of docs/robustness.md (*Tuning*).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .fmt import table
from .single_seed import read_json

__all__ = ["render_tuning", "tuning_report"]


def render_tuning(record: dict[str, Any]) -> str:
    """Markdown tables of a tuning record: budget and chosen setting per family, its values."""
    rows = []
    for f, c in record["chosen"].items():
        b, t = record["budget"][f], c["training"]
        n_out = t["n"] - round(t["within_bounds"] * t["n"])
        rows.append([
            f, f"{b['settings']} ({b['design']} + {b['edge']})", str(b["runs"]),
            f"`{c['label']}`",
            f"{'yes' if c['qualified'] else 'no'} ({'yes' if c['any_qualified'] else 'no'})",
            f"{n_out} of {t['n']} out, {100 * t['within_bounds']:.0f} %",
            f"{t['criterion']:.3f}", f"{t['iae_pos']:.3f}", f"{t['iae_ori']:.3f}",
            f"{t['max_thrust_demand_median']:.1f} ({t['max_thrust_demand_worst']:.1f})",
        ])  # fmt: skip
    budget = table(
        ["family", "settings (design + edge)", "training runs", "chosen",
         "qualified (any qualified)", "within bounds", "median IAE_pos + 1 m·IAE_ori",
         "IAE_pos", "IAE_ori", "peak thrust demand median (worst) N"],
        rows,
    )  # fmt: skip
    values = table(
        ["family", "chosen values"],
        [
            [f, ", ".join(f"{k} = {x}" for k, x in c["values"].items())]
            for f, c in record["chosen"].items()
        ],
    )
    return budget + "\n\n" + values


def tuning_report(root: Path, data: str = "docs/data/tuning/line.json") -> str:
    """``analysis/tune_methods.py``'s record: each family's budget, chosen setting and values."""
    return render_tuning(read_json(root, data))
