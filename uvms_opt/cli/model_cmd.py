"""``uvms-opt model``: a readable summary of the UVMS model."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ..model import load_model
from .common import HelpFormatter

__all__ = ["add_parser", "model_summary", "run"]


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "model", help="summarize the UVMS model (masses, balance, thrusters)",
        description="Print the UVMS's coordinates, masses, weight against buoyancy, the\n"
        "thruster matrix B_v and its pseudo-inverse, the initial joint angles and\n"
        "end-effector position, and the static force n(xi0, 0), of the paper's\n"
        "parameters or of --params.",
        formatter_class=HelpFormatter,
    )  # fmt: skip
    p.add_argument("--params", metavar="FILE", help="parameter TOML (default: the paper's UVMS)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def model_summary(params_path: str | None = None) -> dict[str, Any]:
    """The numbers ``uvms-opt model`` prints, as a JSON-ready dict (SI units)."""
    model = load_model(params_path)
    p = model.params
    xi, zeta = model.initial_state()
    ee = model.forward_kinematics(xi)
    static = model.bias_forces(xi, zeta)
    m = model.mass_matrix(xi)
    return {
        "dofs": {
            "generalized": model.n_dof,
            "vehicle": 6,
            "joints": model.n_joints,
            "actuated": int(model.thrusters.actuated.sum()),
            "unactuated": [i for i, a in enumerate(model.thrusters.actuated) if not a],
        },
        "masses_kg": {
            "vehicle": p.vehicle.mass,
            "links": [link.mass for link in p.manipulator.links],
            "payload": p.payload.mass,
            "mass_matrix_diagonal_at_initial_state": np.diag(m).round(4).tolist(),
        },
        "balance_N": {
            "weight": p.total_weight,
            "buoyancy": p.total_buoyancy,
            "net_downward": round(p.total_weight - p.total_buoyancy, 9) + 0.0,
        },
        "thrusters": {
            "B_v": model.thrusters.B_v.tolist(),
            "B_v_pinv": np.linalg.pinv(model.thrusters.B_v).round(6).tolist(),
            "max_thrust_N": p.thrusters.max_thrust,
            "max_torque_Nm": p.manipulator.max_torque,
        },
        "initial_state": {
            "q_deg": np.degrees(xi[6:]).round(6).tolist(),
            "end_effector_ned_m": ee[:3, 3].round(6).tolist(),
            "static_generalized_force": static.round(6).tolist(),
        },
    }


def _matrix(rows: list[list[float]]) -> str:
    return "\n".join("    " + " ".join(f"{x:8.4f}" for x in row) for row in rows)


def run(args: argparse.Namespace) -> int:
    """Print the summary."""
    s = model_summary(args.params)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    d, ms, b, t, i = s["dofs"], s["masses_kg"], s["balance_N"], s["thrusters"], s["initial_state"]
    print(
        f"UVMS: {d['generalized']} generalized coordinates (6 vehicle + {d['joints']} joints), "
        f"{d['actuated']} actuated; unactuated coordinate(s): {d['unactuated']} (roll)"
    )
    print(f"masses [kg]: vehicle {ms['vehicle']}, links {ms['links']}, payload {ms['payload']}")
    print(f"  diag M(xi0): {ms['mass_matrix_diagonal_at_initial_state']}")
    print(
        f"weight {b['weight']:.2f} N, buoyancy {b['buoyancy']:.2f} N, "
        f"net downward {b['net_downward']:+.2f} N"
    )
    print(f"B_v (|T_i| <= {t['max_thrust_N']} N, |tau_m| <= {t['max_torque_Nm']} N m):")
    print(_matrix(t["B_v"]))
    print("pinv(B_v):")
    print(_matrix(t["B_v_pinv"]))
    print(f"initial q [deg] {i['q_deg']}, end-effector in NED [m] {i['end_effector_ned_m']}")
    print(f"static generalized force n(xi0, 0) {i['static_generalized_force']}")
    return 0
