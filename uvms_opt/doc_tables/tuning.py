"""Generator of the tuning tables: the record ``analysis/tune_methods.py`` writes.

``docs/data/tuning/<scenario>.json`` holds every tuned setting's training summary,
the chosen setting of each method family and the budget; :func:`render_tuning`
turns it into the two tables of docs/robustness.md (*Tuning*), and
:func:`tuning_findings` into the list of what the choice gave up and where
each search stopped.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .fmt import table
from .single_seed import read_json

__all__ = ["render_tuning", "tuning_findings", "tuning_report"]


def _out(t: dict[str, Any]) -> str:
    """``k of n out``: the training runs whose peak demand left the bounds."""
    return f"{t['n'] - round(t['within_bounds'] * t['n'])} of {t['n']} out"


def render_tuning(record: dict[str, Any]) -> str:
    """Markdown tables of a tuning record: budget and chosen setting per family, its values."""
    rows = []
    for f, c in record["chosen"].items():
        b, t = record["budget"][f], c["training"]
        rows.append([
            f, f"{b['settings']} ({b['design']} + {b['edge']})", str(b["runs"]),
            f"`{c['label']}`",
            f"{'yes' if c['qualified'] else 'no'} ({'yes' if c['any_qualified'] else 'no'})",
            f"{_out(t)}, {100 * t['within_bounds']:.0f} %",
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


def tuning_findings(root: Path, data: str = "docs/data/tuning/line.json") -> str:
    """Per family: the settings that beat the chosen one but left the bounds; the edges left.

    A *rejected better* setting ran on all the final draws, has a lower
    criterion than the chosen one and did not qualify; an *edge* is an axis
    whose chosen level is still the last one run, with the reason the search
    stopped there (a plateau: the last step outward changed the criterion by
    less than the tolerance).
    """
    rec = read_json(root, data)
    rule = rec["rule"]["qualify_within_bounds"]
    lines = []
    for f, c in rec["chosen"].items():
        t = c["training"]
        better = sorted(
            (s for s in rec["settings"].values()
             if s["family"] == f and s["training"]["n"] == t["n"]
             and s["training"]["criterion"] < t["criterion"] and not s["training"]["qualified"]),
            key=lambda s: s["training"]["criterion"],
        )  # fmt: skip
        if better:
            parts = [
                f"`{s['tag']}` {s['training']['criterion']:.3f} ({_out(s['training'])})"
                for s in better
            ]
            rejected = (
                f"{len(better)} setting(s) with a lower criterion left the bounds on more than "
                f"{100 * (1 - rule):.0f} % of the runs: " + ", ".join(parts)
            )
        else:
            rejected = "no setting with a lower criterion was rejected"
        stops = [
            f"{e['axis']} = {e['value']:g} ({e['reason']}: {100 * e['relative_change']:+.3f} % "
            f"from {e['inner_value']:g})" if e["reason"] == "plateau"
            else f"{e['axis']} = {e['value']:g} ({e['reason']})"
            for e in c["edge_stops"]
        ]  # fmt: skip
        edge = "; still at an edge: " + ", ".join(stops) if stops else "; no axis at an edge"
        lines.append(
            f"- **{f}**: `{c['label']}`, criterion {t['criterion']:.3f} on {t['n']} runs; "
            f"{rejected}{edge}."
        )
    return "\n".join(lines)
