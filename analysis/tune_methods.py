"""Tune each method's estimator (and the proposed method's T and ρ_max) for its own best result.

Run: ``python analysis/tune_methods.py [--scenario line|circle|all] [--out FILE]``.
The shared gains k1, k2 (and K_E) stay as in the scenario for every method
(the fair comparison of issue 5); what each method may tune is its own
disturbance estimation:

* proposed / idc: the EKF's ``augment`` (a disturbance state for an unbiased
  state estimate) with its ``disturbance_channels`` (all, or the payload's:
  heave, pitch, joints) and ``disturbance_time``, ``model_error`` (Q), IDC's T,
  the fuzzy ρ_max;
* hinf_ekf: the EKF's ``model_error``, the random walk's ``disturbance_time``
  and ``disturbance_channels``.

The criterion is IAE_pos + IAE_ori·(1 m) (the paper's two tracking metrics,
orientation weighted by a 1 m lever) among the settings whose demand B⁺u_c
never leaves the actuator bounds (the paper's claim for its method) and, for
the proposed method, with its fuzzy term on (ρ_max > 0); the table
printed (and written with ``--out``) lists every setting.
"""

import argparse
import json
import sys
from typing import Any

from uvms_opt.io import atomic_write_json
from uvms_opt.sim import load, metrics, simulate

PAYLOAD_CHANNELS = ["z", "theta", "q1", "q2", "q3"]  # where a payload at the end-effector acts
PROPOSED_SETTINGS: list[dict[str, Any]] = [
    {"augment": False, "model_error": me, "T": T, "rho_max": r}
    for me in (0.1, 0.3, 1.0) for T in (0.1, 0.2, 0.4) for r in (0.0, 0.01, 0.03, 0.1, 0.3)
] + [
    {"augment": True, "disturbance_channels": ch, "disturbance_time": td, "model_error": me,
     "T": T, "rho_max": r}
    for ch in ("all", PAYLOAD_CHANNELS) for td in (5.0, 60.0) for me in (0.1, 0.3, 1.0)
    for T in (0.1, 0.2, 0.4) for r in (0.0, 0.01, 0.03, 0.1, 0.3)
]  # fmt: skip
HINF_SETTINGS: list[dict[str, Any]] = [
    {"disturbance_channels": ch, "model_error": me, "disturbance_time": td}
    for ch in ("all", PAYLOAD_CHANNELS) for me in (0.1, 0.3, 1.0)
    for td in (1.0, 5.0, 20.0, 60.0)
]  # fmt: skip


def _changes(setting: dict[str, Any], controller: str) -> dict[str, Any]:
    keys = ("augment", "model_error", "disturbance_time", "disturbance_channels")
    est = {k: setting[k] for k in keys if k in setting}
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


def tune(scenario: str, method: str, settings: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for i, setting in enumerate(settings, 1):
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
        print(f"[{i}/{len(settings)}] {json.dumps(row)}", flush=True)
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
        for method, grid in (("proposed", PROPOSED_SETTINGS), ("hinf_ekf", HINF_SETTINGS)):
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
        atomic_write_json(args.out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
