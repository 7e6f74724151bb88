"""What happens after the thruster failure of the ``fault`` scenario, per method.

Run after ``uvms-opt compare --scenario fault --out out/compare`` (or ``all``):
``python analysis/fault_recovery.py [--runs out/compare/runs]``. Prints, per
method, the end-effector error before and after the failure and how far the
vehicle's pitch and yaw and the first two joints leave their plan afterwards —
how the vehicle and the arm share the loss of the failed thruster.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from uvms_opt.sim import load
from uvms_opt.sim.storage import read_parquet


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="out/compare/runs")
    args = parser.parse_args()
    fault = load("fault").plant.fault
    assert fault is not None
    for path in sorted(Path(args.runs).glob("fault_*.parquet")):
        c = read_parquet(path)
        after = c["t"] >= fault.start
        e = c["ee_error_position"]
        names = ("theta", "psi", "q1", "q2")
        dev = [np.degrees(np.abs(c[f"xi.{n}"] - c[f"xi_d.{n}"])[after].max()) for n in names]
        print(
            f"{path.stem[6:]:18s} max |e_pos| before {1e3 * e[~after].max():7.1f} mm, after "
            f"{1e3 * e[after].max():7.1f} mm (mean {1e3 * e[after].mean():6.1f} mm); "
            "max deviation from the plan after: "
            + ", ".join(f"{n} {d:.1f}°" for n, d in zip(names, dev, strict=True))
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
