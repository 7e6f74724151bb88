"""Generators of the one-seed tables: ``uvms-opt compare`` and the energy recipes.

Each reads a docs/data file (paths relative to the repository) and returns a
Markdown table (:mod:`.blocks`).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

from ..exceptions import ParameterError
from .fmt import DASH, METRIC_LABELS, fixed, metric, signed, table

__all__ = [
    "comparison_findings",
    "comparison_metrics",
    "comparison_recast",
    "energy_tasks",
    "holding_optimum",
    "holding_sensors",
]

COMPARISON = "docs/data/comparison.json"


@cache
def _read(path: Path, mtime: float) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def read_json(root: Path, rel: str) -> Any:
    """The JSON file ``rel`` of the repository ``root`` (cached while unchanged)."""
    path = root / rel
    if not path.is_file():
        raise ParameterError("data", f"{rel} is not a file")
    return _read(path, path.stat().st_mtime)


def _list(s: str) -> list[str]:
    return [w.strip() for w in s.split(",") if w.strip()]


def _cell(text: str) -> str:
    """``text`` as a table cell: its ``|`` escaped."""
    return text.replace("|", "\\|")


def _scenario(root: Path, scenario: str, data: str) -> dict[str, Any]:
    scenarios = read_json(root, data)["scenarios"]
    if scenario not in scenarios:
        raise ParameterError("scenario", f"{scenario!r} not in {data} ({', '.join(scenarios)})")
    return scenarios[scenario]


_COMPARISON_COLUMNS = (
    "iae_pos",
    "iae_ori",
    "energy",
    "work",
    "max_thrust",
    "max_torque",
    "max_thrust_demand",
    "max_torque_demand",
    "time_at_bound",
)


def comparison_metrics(root: Path, scenario: str, methods: str = "", data: str = COMPARISON) -> str:
    """One scenario of ``comparison.json``: every metric and the status per method."""
    s = _scenario(root, scenario, data)
    names = _list(methods) or list(s["methods"])
    rows = [
        [m, *(metric(k, s["methods"][m][k]) for k in _COMPARISON_COLUMNS), _cell(s["status"][m])]
        for m in names
    ]
    return table(["method", *(METRIC_LABELS[k] for k in _COMPARISON_COLUMNS), "status"], rows)


_FINDINGS = (
    ("energy_c1_vs_c2", "energy, proposed_c1 below proposed_c2"),
    ("iae_pos_vs_hinf", "IAE_pos, proposed_c1 below hinf_ekf_c1"),
    ("iae_ori_vs_hinf", "IAE_ori, proposed_c1 below hinf_ekf_c1"),
)


def comparison_findings(root: Path, scenarios: str = "line,circle", data: str = COMPARISON) -> str:
    """The paper's findings on one seed: measured reduction and the paper's, per scenario."""
    names = _list(scenarios)
    header = ["finding"] + [f"{n}: {w}" for n in names for w in ("ours", "paper")]
    rows = []
    for key, label in _FINDINGS:
        cells = [label]
        for n in names:
            f = _scenario(root, n, data)["findings"]
            paper = f["paper_claim_pct"].get(key)
            cells += [
                fixed(f["measured_reduction_pct"][key], 1) + " %",
                DASH if paper is None else fixed(paper, 1) + " %",
            ]
        rows.append(cells)
    cells = ["proposed_c1's demand within the bounds"]
    for n in names:
        s = _scenario(root, n, data)
        f, m = s["findings"], s["methods"]["proposed_c1"]
        ok = f["measured_reduction_pct"]["proposed_c1_within_bounds"]
        cells.append(
            f"{'yes' if ok else 'no'} ({fixed(m['max_thrust_demand'], 1)} N, "
            f"{fixed(m['max_torque_demand'], 2)} N·m)"
        )
        paper = f.get("paper_claim_within_bounds")
        cells.append(DASH if paper is None else ("yes" if paper else "no"))
    rows.append(cells)
    return table(header, rows)


def comparison_recast(
    root: Path,
    scenario: str,
    methods: str,
    metrics: str = "iae_pos,iae_ori,energy,time_at_bound",
    reference: str = "proposed_c1",
    relative: str = "iae_pos,iae_ori",
    data: str = COMPARISON,
) -> str:
    """Methods against ``reference`` on one scenario; ``relative`` metrics also in % of it.

    The last column is the end-effector's largest distance from its path
    (``health.max_ee_error_position``, whole run), then the status.
    """
    s = _scenario(root, scenario, data)
    keys, rel = _list(metrics), set(_list(relative))
    ref = s["methods"][reference]
    rows = []
    for m in _list(methods):
        v = s["methods"][m]
        cells = [m]
        for k in keys:
            c = metric(k, v[k])
            if k in rel and m != reference and ref[k]:
                c += f" ({signed(100.0 * (v[k] - ref[k]) / ref[k], 1)} %)"
            cells.append(c)
        cells += [fixed(1000.0 * s["health"][m]["max_ee_error_position"], 0), _cell(s["status"][m])]
        rows.append(cells)
    header = ["method", *(METRIC_LABELS[k] for k in keys), "max ‖e_pos‖ [mm]", "status"]
    return table(header, rows)


def energy_tasks(root: Path, data: str) -> str:
    """``analysis/energy_tasks.py``'s rows: each ``[planner.hqp]`` setting against proposed_c2."""
    rows = []
    for r in read_json(root, data):
        ref = r["setting"] == "proposed_c2"
        name = "proposed_c2 (reference)" if ref else r["setting"]
        rows.append(
            [
                name.replace("|", "\\|"),
                *(
                    metric(k, r[k])
                    for k in ("iae_pos", "iae_ori", "energy", "max_thrust_demand", "time_at_bound")
                ),
                DASH if ref else fixed(r["energy_saving_pct"], 1) + " %",
            ]
        )
    header = [
        "proposed_hqp_qp setting (`[planner.hqp]`)",
        "IAE_pos [m·s]",
        "IAE_ori [rad·s]",
        "energy [N²·s]",
        "peak thrust demand [N]",
        "at a bound [s]",
        "energy saving",
    ]
    return table(header, rows)


def _start_key(r: dict[str, Any]) -> str:
    if r["start"] == "shipped":
        return "shipped"
    return f"{r['pitch_limit_deg']:g}:{r['joint_weight']:g}"


def _start_label(key: str) -> str:
    if key == "shipped":
        return "shipped start"
    pitch, weight = key.split(":")
    return f"optimum {pitch}°, {weight}"


def _rows_of(root: Path, data: str, variant: str) -> dict[str, dict[str, Any]]:
    return {_start_key(r): r for r in read_json(root, data)["rows"] if r["variant"] == variant}


def holding_optimum(
    root: Path,
    starts: str,
    variant: str = "shipped filter",
    data: str = "docs/data/holding_optimum.json",
) -> str:
    """proposed_c2 from holding-optimal starts (``pitch:weight`` or ``shipped``), ``variant``."""
    import numpy as np

    by = _rows_of(root, data, variant)
    rows = []
    for key in _list(starts):
        if key not in by:
            raise ParameterError("starts", f"{key!r} not in {data} ({', '.join(by)})")
        r = by[key]
        if "xi" in r:
            theta, q2, q3 = np.degrees([r["xi"][4], r["xi"][7], r["xi"][8]])
            angles = f"{fixed(theta, 1)}, {fixed(q2, 1)}, {fixed(q3, 1)}"
            force = fixed(r["holding_sq"], 1)
        else:
            angles = force = DASH
        saving = DASH if "saving_pct" not in r else fixed(r["saving_pct"], 1) + " %"
        rows.append(
            [
                _start_label(key),
                force,
                angles,
                metric("iae_pos", r["iae_pos"]),
                metric("energy", r["energy"]),
                saving,
            ]
        )
    header = [
        "start (\\|θ\\| limit, joint weight)",
        "‖F_h‖² [N²]",
        "θ, q2, q3 [°]",
        "IAE_pos [m·s]",
        "energy [N²·s]",
        "energy saving",
    ]
    return table(header, rows)


_SENSOR_VARIANTS = (
    ("ideal sensors", "ideal sensors"),
    ("offsets only (σ 0)", "offsets only"),
    ("σ only (offsets 0)", "σ only"),
    ("shipped filter", "as specified"),
)


def holding_sensors(root: Path, starts: str, data: str = "docs/data/holding_optimum.json") -> str:
    """IAE_pos of proposed_c2 from each start with the sensors taken apart; mean error [mm]."""
    by = {v: _rows_of(root, data, v) for v, _ in _SENSOR_VARIANTS}
    rows = []
    for key in _list(starts):
        spec = by["shipped filter"][key]
        ideal = by["ideal sensors"][key]
        mean = " → ".join(
            "(" + ", ".join(signed(1000.0 * x, 0) for x in r["mean_ee_error"]) + ")"
            for r in (ideal, spec)
        )
        saving = DASH if "saving_pct" not in spec else fixed(spec["saving_pct"], 1) + " %"
        rows.append(
            [
                _start_label(key),
                *(metric("iae_pos", by[v][key]["iae_pos"]) for v, _ in _SENSOR_VARIANTS),
                mean,
                saving,
            ]
        )
    header = [
        "start (\\|θ\\| limit, joint weight)",
        *(label for _, label in _SENSOR_VARIANTS),
        "mean error, ideal → specified (x, y, z) [mm]",
        "saving as specified",
    ]
    return table(header, rows)
