"""The HQP planner's energy tasks against proposed_c2 on a scenario (issue 6's energy target).

Run: ``python analysis/energy_tasks.py [--scenario line] [--sensors ideal] [--out FILE]``.
Each row is one setting of ``[planner.hqp]`` (the energy tasks of
``uvms_opt/planning/tasks/``), run as proposed_hqp_qp; the energy saving is
against proposed_c2 on the same scenario, and the tracking (IAE_pos) is
reported beside it, since the target asks for the saving "at no worse IAE_pos".
``--sensors ideal`` runs every row, the reference included, with the sensors'
offsets and σ at zero: what the plan saves when the estimate is not what
decides the tracking (docs/results.md).
"""

import argparse
import json
import sys
from typing import Any

from uvms_opt.io import atomic_write_json
from uvms_opt.sim import ideal_plant, load, metrics, simulate

SETTINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("default (no energy task)", {}),
    ("one-step effort as level 1", {"effort_level": 1}),
    ("static-effort gradient as level 1, k_g 0.3", {"gradient_level": 1, "gradient_gain": 0.3}),
    ("static-effort gradient as level 1, k_g 0.5", {"gradient_level": 1, "gradient_gain": 0.5}),
    ("static-effort gradient as level 1, k_g 1", {"gradient_level": 1, "gradient_gain": 1.0}),
    ("static-effort gradient as level 1, k_g 3", {"gradient_level": 1, "gradient_gain": 3.0}),
    ("weighted mode, effort weight 1", {"mode": "weighted", "effort_weight": 1.0}),
    (
        "holding task as level 1, |θ| ≤ 0.17 rad (defaults: T_h 5 s, λ 0.3)",
        {"holding_level": 1, "pitch_limit": 0.17},
    ),
    (
        "holding task as level 1, |θ| ≤ 0.17 rad, T_h 2 s, λ 0.1",
        {"holding_level": 1, "pitch_limit": 0.17, "holding_time": 2.0, "holding_damping": 0.1},
    ),
    ("holding task as level 1, |θ| ≤ 0.1 rad", {"holding_level": 1, "pitch_limit": 0.1}),
    (
        "holding task as level 1, |θ| ≤ 0.17 rad, joint weight 5",
        {"holding_level": 1, "pitch_limit": 0.17, "holding_joint_weight": 5.0},
    ),
)
IDEAL_SENSORS = {"sensors": ideal_plant()["sensors"]}  # offsets and σ at zero
KEYS = ("iae_pos", "iae_ori", "energy", "work", "time_at_bound", "max_thrust_demand")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="line")
    parser.add_argument("--sensors", choices=("specified", "ideal"), default="specified",
                        help="the scenario's sensors (default) or ideal ones")  # fmt: skip
    parser.add_argument("--out", help="write the rows as JSON")
    args = parser.parse_args()
    sensors = IDEAL_SENSORS if args.sensors == "ideal" else {}
    base = metrics(simulate(load(args.scenario, sensors), "c2", "proposed"))
    rows = [{"setting": "proposed_c2", **{k: base[k] for k in KEYS}}]
    print(json.dumps(rows[0]), flush=True)
    for label, hqp in SETTINGS:
        changes = {**sensors, "planner": {"hqp": hqp}}
        r = simulate(load(args.scenario, changes), "hqp", "proposed", "qp")
        m = metrics(r)
        row = {"setting": label, "hqp": hqp, "status": r.status, **{k: m[k] for k in KEYS}}
        row["energy_saving_pct"] = 100.0 * (1.0 - m["energy"] / base["energy"])
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.out:
        atomic_write_json(args.out, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
