"""Tune each method's estimator (and the proposed method's T and ρ_max) for its own best result.

Run: ``python analysis/tune_methods.py [--scenario line|circle|all] [--out FILE]``.
The shared gains k1, k2 (and K_E) stay as in the scenario for every method
(the fair comparison of issue 5); what each method may tune is its own
disturbance estimation:

* proposed / idc: the EKF's ``augment`` (a disturbance state for an unbiased
  state estimate) and ``model_error`` (Q), IDC's T, the fuzzy ρ_max;
* hinf_ekf: the EKF's ``model_error`` and the random walk's ``disturbance_time``.

The criterion is IAE_pos + IAE_ori·(1 m) (the paper's two tracking metrics,
orientation weighted by a 1 m lever) among the settings whose demand B⁺u_c
never leaves the actuator bounds (the paper's claim for its method) and, for
the proposed method, with its fuzzy term on (ρ_max > 0); the table
printed (and written with ``--out``) lists every setting.
"""

import argparse
import itertools
import json
import sys
from typing import Any

from uvms_opt.sim import load, metrics, simulate

PROPOSED_GRID = {
    "augment": [False, True],
    "model_error": [0.1, 1.0],
    "T": [0.1, 0.2, 0.4],
    "rho_max": [0.0, 0.1, 0.3],
}
HINF_GRID = {"model_error": [0.1, 1.0], "disturbance_time": [1.0, 5.0, 20.0]}


def _changes(setting: dict[str, Any], controller: str) -> dict[str, Any]:
    est = {k: setting[k] for k in ("augment", "model_error", "disturbance_time") if k in setting}
    if controller == "hinf_ekf":  # the baseline's own filter is its [estimator.hinf_ekf] table
        est = {"hinf_ekf": est}
    ctrl: dict[str, Any] = {}
    if "T" in setting:
        ctrl["T"] = setting["T"]
    if "rho_max" in setting:
        r = setting["rho_max"]
        ctrl["fuzzy"] = {"rho_max": [r, r, r, 0.0, r, r, r, r, r]}
    return {"estimator": est, "controller": ctrl}


def _score(m: dict[str, float]) -> float:
    return m["iae_pos"] + m["iae_ori"]


def tune(scenario: str, method: str, grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    rows = []
    keys = list(grid)
    for values in itertools.product(*(grid[k] for k in keys)):
        setting = dict(zip(keys, values, strict=True))
        controller = "hinf_ekf" if method == "hinf_ekf" else "proposed"
        sc = load(scenario, _changes(setting, controller))
        r = simulate(sc, "c1", controller)
        m = metrics(r)
        row = {
            **setting,
            "status": r.status,
            **{
                k: m[k]
                for k in (
                    "iae_pos",
                    "iae_ori",
                    "energy",
                    "time_at_bound",
                    "max_thrust_demand",
                    "sim_s",
                )
            },
        }
        row["score"] = _score(m)
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="line")
    parser.add_argument("--out", help="write the rows as JSON")
    args = parser.parse_args()
    scenarios = ["line", "circle"] if args.scenario == "all" else [args.scenario]
    out: dict[str, Any] = {}
    for sc in scenarios:
        for method, grid in (("proposed", PROPOSED_GRID), ("hinf_ekf", HINF_GRID)):
            print(f"# {sc} {method}", flush=True)
            rows = tune(sc, method, grid)
            # "proposed" includes its fuzzy term (ρ_max > 0; ρ_max = 0 is the idc ablation)
            ok = [
                r
                for r in rows
                if r["status"] == "ok" and r["time_at_bound"] == 0.0 and r.get("rho_max", 1.0) > 0
            ]
            best = min(ok or rows, key=lambda r: r["score"])
            print(f"# best {sc} {method}: {json.dumps(best)}", flush=True)
            out[f"{sc}/{method}"] = {"rows": rows, "best": best}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
