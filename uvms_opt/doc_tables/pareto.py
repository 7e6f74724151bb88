"""Generator of the Pareto tables: the record ``analysis/pareto.py`` writes.

``docs/data/pareto_<scenario>.json`` holds, per planner setting run under the
proposed controller on the evaluation draws, the median energy and IAE_pos
with their bootstrap CIs, the ratios to the reference method, the bounds-held
fraction and statuses, and the target; :func:`render_pareto` makes its table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .fmt import fixed, pct, pvalue, signed, table
from .single_seed import read_json

__all__ = ["pareto_table", "render_pareto"]


def _ci(c: dict[str, Any], decimals: int) -> str:
    """``median (low–high)``."""
    return (
        f"{fixed(c['median'], decimals)} ({fixed(c['ci_low'], decimals)}–"
        f"{fixed(c['ci_high'], decimals)})"
    )


def _paired(d: dict[str, Any] | None) -> str:
    """The paired difference's median, its bootstrap CI and the Wilcoxon p-value."""
    if not d or d.get("median") is None:
        return "—"
    return (
        f"{signed(d['median'], 3)} ({signed(d['ci_low'], 3)}, {signed(d['ci_high'], 3)}; "
        f"{pvalue(d.get('p_wilcoxon'))})"
    )


def render_pareto(record: dict[str, Any]) -> str:
    """The command line, one row per setting, and the target's verdict."""
    d, t = record["draws"], record["target"]
    ref = t["reference"]
    rows = [
        [
            f"`{e['label']}`", e["description"].replace("|", "\\|"), _ci(e["energy"], 0),
            pct(e["energy_ratio"], 1),
            _ci(e["iae_pos"], 3), pct(e["iae_pos_ratio"], 1),
            _paired(e.get(f"iae_pos_minus_{ref}")), pct(e["bounds_held"], 1),
            f"{fixed(e.get('max_thrust_demand_median'), 1)} / "
            f"{fixed(e.get('max_torque_demand_median'), 2)}",
            str(e["failures"]), ", ".join(f"{k} {v}" for k, v in e["statuses"].items()),
            "yes" if e["on_front"] else "", "yes" if e["in_target"] else "",
        ]
        for e in record["settings"]
    ]  # fmt: skip
    body = table(
        ["setting", "planner change", "median energy [N²·s] (95 % CI)", f"vs {ref}",
         "median IAE_pos [m·s] (95 % CI)", f"vs {ref}",
         f"IAE_pos − {ref}, paired [m·s] (95 % CI; p)", "bounds held",
         "peak demand N / N·m (median)", "failed", "statuses",
         "front", "target"],
        rows,
    )  # fmt: skip
    met = ", ".join(f"`{x}`" for x in t["met_by"]) or "none"
    front = ", ".join(f"`{x}`" for x in record["pareto_front"])
    verdict = (
        f"Target: energy ≤ {fixed(t['energy_max'], 0)} N²·s ({t['energy_factor']:g} × {ref}'s) "
        f"at IAE_pos ≤ {fixed(t['iae_pos_max'], 3)} m·s, bounds held ≥ "
        f"{pct(t['bounds_held_min'])}: met by {met}. Pareto front: {front}."
    )
    out = [f"{record['scenario']}: {d['what']}; `{record['command']}`", "", body, "", verdict]
    choice = record.get("choice")
    if choice is not None:
        chosen = f"`{choice['chosen']}`" if choice["chosen"] else "none"
        out += ["", f"Chosen by the rule ({choice['rule']}): {chosen}."]
    if record["notes"]:
        out += ["", "Notes: " + "; ".join(record["notes"]) + "."]
    return "\n".join(out)


def pareto_table(root: Path, data: str = "docs/data/pareto_line.json") -> str:
    """``analysis/pareto.py``'s record: every planner setting's energy and IAE_pos."""
    return render_pareto(read_json(root, data))
