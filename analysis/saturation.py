"""Saturated periods of the shipped runs: the measurement behind ``max_saturated_fraction``.

``python analysis/saturation.py --out docs/data/saturation.json`` runs every
method of :data:`uvms_opt.sim.compare.PAPER_METHODS` on the line, circle, tight
and fault scenarios, and two runs saturated in every period (the line, 5 s, with
5 N of thrust and 3 N·m of torque, proposed_c1 with QP allocation and with the
pseudo-inverse), and prints each run's saturated fraction (a ``saturated``
allocation with ‖u_c − τ‖ > 1 % ‖u_c‖, :func:`uvms_opt.sim.status.saturated_periods`),
its share of ``saturated`` allocations, its status and message. Each run is
also assessed with saturation ignored (``max_saturated_fraction = 1``), which is
the status before the rule. docs/reliability.md, "Honest status".
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.sim import load, simulate
from uvms_opt.sim.compare import PAPER_METHODS, parse_method
from uvms_opt.sim.status import assess

SCENARIOS = ("line", "circle", "tight", "fault")
SATURATED = {"duration": 5.0, "plant": {"max_thrust": 5.0, "max_torque": 3.0}}
"""The line with actuators too weak for it: every period saturated."""


def _row(scenario: str, method: str, overrides: dict[str, Any] | None) -> dict[str, Any]:
    ctrl, planner, alloc = parse_method(method)
    sc = load(scenario, overrides) if overrides else load(scenario)
    r = simulate(sc, planner=planner, controller=ctrl, allocator=alloc)
    h = r.health
    assert h is not None
    before = assess(r.planner_status, r.allocation_status, r.ee_error_position,
                    h.ee_error_limit)  # fmt: skip
    was = r.status if r.status == "diverged" else ("degraded" if before.degraded else "ok")
    return {
        "scenario": scenario + (" (5 N, 3 N·m, 5 s)" if overrides else ""),
        "method": method,
        "periods": h.n_steps,
        "saturated_periods": h.n_allocation_saturated,
        "saturated_fraction": round(h.saturated_fraction, 4),
        "saturated_status_fraction": round(
            float(np.mean(r.allocation_status.astype(str) == "saturated")), 4
        ),
        "max_ee_error_position": round(h.max_ee_error_position, 4),
        "status": r.status,
        "status_without_saturation": was,
        "message": r.message,
    }


def main(argv: list[str] | None = None) -> int:
    """Run; print a table; write ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    cases: list[tuple[str, str, dict[str, Any] | None]] = [
        (s, m, None) for s in SCENARIOS for m in PAPER_METHODS
    ]
    cases += [("line", m, SATURATED) for m in ("proposed_c1_qp", "proposed_c1")]
    rows = []
    for scenario, method, overrides in cases:
        row = _row(scenario, method, overrides)
        rows.append(row)
        print(f"{row['scenario']:24s} {method:16s} saturated {row['saturated_fraction']:.3f} "
              f"(status 'saturated' {row['saturated_status_fraction']:.3f}) "
              f"{row['status_without_saturation']} -> {row['status']}", flush=True)  # fmt: skip
    changed = [r for r in rows if r["status"] != r["status_without_saturation"]]
    report = {"command": "python analysis/saturation.py " + " ".join(sys.argv[1:]),
              "rows": rows, "changed_status": len(changed)}  # fmt: skip
    print(f"status changed by the saturation rule: {len(changed)} of {len(rows)} runs")
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
