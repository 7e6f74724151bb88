"""The two end-effector laws (``controller.ee_law``) on the ideal and the full plant.

``python analysis/ee_law.py [--out docs/data/ee_law.json]`` runs proposed_c1
with ``ee_law = "term"`` (Jᵀ K_E e_E as printed, the default) and
``"priority"`` (the end-effector position first, through the underactuated
dynamics) on the line and the circle: on the ideal plant of
``tests/test_sim.py`` (no uncertainty, current, payload, noise or lag), on the
full plant of the scenario, with the EKF and with the exact state, and with
one of the full plant's effects switched off at a time (line). Prints one line
per run and writes the metrics (docs/model.md §9).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from uvms_opt.io import atomic_write_json
from uvms_opt.sim import ideal_plant, load, metrics, simulate
from uvms_opt.validation import merge_tables

IDEAL = ideal_plant()  # no uncertainty, current, payload, lag; exact measurements
WITHOUT = {  # the full plant with one effect off
    "sensor noise and offsets": {"sensors": ideal_plant()["sensors"]},
    "payload": {"plant": {"payload_mass": 0.0, "payload_net_weight": 0.0}},
    "current": {"plant": {"current": "none"}},
    "uncertainty": {"plant": {"uncertainty": 0.0}},
    "lag": {"plant": {"time_constant": 0.0, "efficiency": 1.0}},
}
KEYS = ("iae_pos", "iae_ori", "energy", "max_thrust", "max_torque", "time_at_bound",
        "max_ee_error_position", "final_ee_error_position")  # fmt: skip


def cases() -> list[tuple[str, str, dict, str]]:
    """(label, scenario, changes, estimator) of every run."""
    out = []
    for sc in ("line", "circle"):
        out += [(f"{sc} ideal", sc, IDEAL, "ekf"), (f"{sc} full", sc, {}, "ekf"),
                (f"{sc} full, exact state", sc, {}, "exact")]  # fmt: skip
    out += [(f"line full without {k}", "line", ch, "ekf") for k, ch in WITHOUT.items()]
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="JSON file to write")
    args = parser.parse_args()
    rows = []
    todo = cases()
    for i, (label, sc, changes, est) in enumerate(todo, 1):
        for law in ("term", "priority"):
            r = simulate(load(sc, merge_tables(changes, {"controller": {"ee_law": law}})),
                         estimator=est)  # fmt: skip
            all_metrics = metrics(r)
            m = {k: all_metrics[k] for k in KEYS}
            m["max_abs_roll_deg"] = float(np.degrees(np.abs(r.xi[:, 3]).max()))
            rows.append({"case": label, "ee_law": law, "status": r.status, **m})
            print(
                f"[{i}/{len(todo)}] {label:28s} {law:8s} {r.status:8s} "
                f"IAE_pos {m['iae_pos']:7.3f}  IAE_ori {m['iae_ori']:7.3f}  "
                f"energy {m['energy']:8.0f}  at bound {m['time_at_bound']:5.2f} s  "
                f"max |e_pos| {1e3 * m['max_ee_error_position']:7.2f} mm  "
                f"max |roll| {m['max_abs_roll_deg']:5.1f}°",
                flush=True,
            )
    if args.out is not None:
        atomic_write_json(args.out, {"command": f"python analysis/ee_law.py --out {args.out}",
                                     "runs": rows})  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
