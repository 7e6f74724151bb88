"""The closed-form planners through the q1 = 0 rank loss: a crossing path, the paper's paths.

``python analysis/q1_crossing.py [--out docs/data/q1_crossing.json]
[--figure docs/figures/q1_crossing.png]``

Without roll the end-effector Jacobian loses a rank at q1 = 0 (docs/model.md
§8). Each plan here runs on the nominal model alone (no simulation), with the
closed form evaluated three ways: through the normal equations
(J W^{-1} Jᵀ)^+ as printed — the evaluation before the SVD one, rebuilt here
from the public ``weighted_pseudoinverse`` —, through the SVD of J (the
library's), and with the singularity-robust damping (ε = λ_max, exact or
damped projector). Per plan: the least singular value of J on the actuated
columns and of J W^{-1} Jᵀ, how many samples fall under the normal equations'
cut, the peaks of ||ζ_d|| and ||ζ̇_d||, the predicted actuator demand
B^+(M* ζ̇_d + n*) (nominal model, no current or payload) against the ±60 N /
±3 N·m bounds, and the planned end-effector error. The rows:

* ``crossing``: a path whose heading turns toward +y and back, so that q1
  (which follows −α3 (y − y0)) crosses 0 slowly at t ≈ 31.4 s;
* ``paper``: the line and the circle, each evaluation against the normal
  equations (the largest change of ξ_d);
* ``static_roll``: the line and the circle with ``roll = "static"``, where the
  primary task itself asks for a rotation about the unreachable axis at q1 ≈ 0;
* ``closed_loop``: proposed_c1, proposed_c2, hinf_ekf_c1 and idc_c1 simulated
  on the full plant (the line scenario's) on the crossing path and on the paper's
  two, with the plan of each evaluation (``build_method`` with the planner object).
"""

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

import uvms_opt
from uvms_opt.io import atomic_write_bytes, atomic_write_json
from uvms_opt.planning import ClosedFormResolver, ClosedLoopPlanner, PlannerConfig, load_scenario
from uvms_opt.planning.closed_form import RCOND, Variant, paper_motion_distribution
from uvms_opt.planning.closed_form import weighted_pseudoinverse as normal_equations
from uvms_opt.planning.planner import Plan, build_tasks
from uvms_opt.planning.trajectories import HalfSineProfile, PolylinePath, Trajectory
from uvms_opt.sim import Scenario, build_method, load, metrics, nominal_model

#: The crossing path: waypoints as offsets in NED from the end-effector's start [m],
#: corners blended with this radius [m], half-sine phases [s].
CROSSING_WAYPOINTS = ((0.0, 0.0, 0.0), (2.0, 0.5, 0.6), (8.0, -0.1, 1.0))
CROSSING_BLEND = 1.0
CROSSING_PHASES = (10.0, 20.0, 10.0)
#: ε = λ_max of the damped rows.
DAMPINGS = (1e-3, 1e-2, 3e-2)
BOUNDS = (60.0, 3.0)  # thrust [N], torque [N·m]
VARIANTS = ("pinv", "c2", "c1")
METHODS = (("proposed", "c1"), ("proposed", "c2"), ("hinf_ekf", "c1"), ("idc", "c1"))
CLOSED_LOOP_KEYS = (
    "iae_pos", "iae_ori", "energy", "max_thrust_demand", "max_torque_demand", "time_at_bound",
)  # fmt: skip


class NormalEquationsResolver(ClosedFormResolver):
    """(6), (41), (7) with J_W^+ = W^{-1} Jᵀ (J W^{-1} Jᵀ)^+ and N = I − J_W^+ J as printed.

    The pinv variant (6) is the parent's (the pseudo-inverse of J itself).
    """

    def resolve(  # noqa: D102
        self,
        jac: np.ndarray,
        v_e: np.ndarray,
        jac_s: np.ndarray | None = None,
        v_s: np.ndarray | None = None,
        damping: np.ndarray | None = None,
        zeta_prev: np.ndarray | None = None,
    ) -> np.ndarray:
        if self.variant is Variant.PINV or jac_s is None or v_s is None:
            return super().resolve(jac, v_e, jac_s, v_s, damping, zeta_prev)
        idx = np.flatnonzero(self.actuated)
        j = np.ascontiguousarray(jac[:, idx])
        jw = normal_equations(j, self.w_inverse)
        null = np.eye(idx.size) - jw @ j
        rhs = jw @ v_e + null @ (np.linalg.pinv(jac_s[:, idx], RCOND) @ v_s)
        if self.variant is Variant.C1 and damping is not None:
            rhs = np.linalg.solve(np.eye(idx.size) + null * damping[idx], rhs)
        out = np.zeros(jac.shape[1])
        out[idx] = rhs
        return out


def crossing_trajectory(model: uvms_opt.UVMSModel) -> Trajectory:
    """The crossing path from the end-effector's initial pose."""
    pose = model.forward_kinematics(model.initial_state()[0])
    path = PolylinePath(pose[:3, 3] + np.array(CROSSING_WAYPOINTS), CROSSING_BLEND)
    return Trajectory(
        path, HalfSineProfile.from_length(path.length, *CROSSING_PHASES), pose[:3, :3]
    )


def evaluations() -> dict[str, dict[str, Any]]:
    """Label → resolver class and settings (the damped projector at ε = 0.01 only)."""
    out: dict[str, dict[str, Any]] = {
        "normal_equations": {"cls": NormalEquationsResolver},
        "svd": {"cls": ClosedFormResolver},
    }
    for d in DAMPINGS:
        for proj in ("exact", "damped") if d == 1e-2 else ("exact",):
            out[f"damped {d:g} {proj}"] = {
                "cls": ClosedFormResolver,
                "singular_threshold": d, "singular_damping": d, "singular_projector": proj,
            }  # fmt: skip
    return out


def planner_with(
    model: uvms_opt.UVMSModel, config: PlannerConfig, evaluation: dict[str, Any]
) -> ClosedLoopPlanner:
    """The closed-form planner of ``config`` with the resolver of ``evaluation``."""
    settings = {k: v for k, v in evaluation.items() if k != "cls"}
    resolver = evaluation["cls"](
        config.variant, model.thrusters.actuated, paper_motion_distribution(), **settings
    )
    tasks = build_tasks(model, config)
    return ClosedLoopPlanner(
        model, resolver, tasks.primary, tasks.secondary, tasks.self_motion, config.dt, tasks.roll
    )


def plan_with(
    model: uvms_opt.UVMSModel, config: PlannerConfig, evaluation: dict[str, Any]
) -> tuple[Plan, ClosedFormResolver]:
    """The closed-form plan of ``config`` with the resolver of ``evaluation``."""
    planner = planner_with(model, config, evaluation)
    return planner.run(), planner.resolver


def closed_loop(
    scenario: Scenario, controller: str, variant: str, evaluation: dict[str, Any]
) -> dict[str, Any]:
    """The metrics of one simulated run with the plan of ``evaluation``."""
    config = dataclasses.replace(scenario.planner, variant=variant)
    planner = planner_with(nominal_model(scenario), config, evaluation)
    result = build_method(scenario, planner, controller).run()
    m = metrics(result)
    return {"status": result.status, **{k: float(m[k]) for k in CLOSED_LOOP_KEYS}}


def measure(model: uvms_opt.UVMSModel, plan: Plan, resolver: ClosedFormResolver) -> dict[str, Any]:
    """The row of one plan (see the module docstring)."""
    idx = np.flatnonzero(model.thrusters.actuated)
    n = len(plan.time)
    sigma, sigma_normal, under_cut = np.zeros(n), np.zeros(n), np.zeros(n, bool)
    demand = np.zeros((n, model.thrusters.n_inputs))
    for k in range(n):
        j = model.jacobian(plan.xi[k])[:, idx]
        sigma[k] = np.linalg.svd(j, compute_uv=False)[-1]
        s = np.linalg.svd(j @ resolver.w_inverse @ j.T, compute_uv=False)
        sigma_normal[k], under_cut[k] = s[-1], s[-1] <= RCOND * s[0]
        tau = model.inverse_dynamics(plan.xi[k], plan.zeta[k], plan.zeta_dot[k])
        demand[k] = model.thrusters.B_pinv @ tau
    n_thr = model.thrusters.n_inputs - model.n_joints
    thrust, torque = np.abs(demand[:, :n_thr]).max(1), np.abs(demand[:, n_thr:]).max(1)
    speed, accel = np.linalg.norm(plan.zeta, axis=1), np.linalg.norm(plan.zeta_dot, axis=1)
    q1 = plan.xi[:, 6]
    moving = plan.time > 1.0  # the plans start at q1 = 0 exactly
    crossings = np.flatnonzero(moving[1:] & (np.sign(q1[1:]) != np.sign(q1[:-1]))) + 1
    return {
        "status": plan.status,
        "sigma_min_after_1s": float(sigma[moving].min()),
        "sigma_min_normal_after_1s": float(sigma_normal[moving].min()),
        "samples_under_normal_cut_after_1s": int(under_cut[moving].sum()),
        "q1_crossings": [
            {
                "t": float(plan.time[c]),
                "sigma_min_within_1s": float(sigma[near].min()),
                "samples_under_normal_cut_within_1s": int(under_cut[near].sum()),
            }
            for c in crossings
            for near in [np.abs(plan.time - plan.time[c]) <= 1.0]
        ],
        "peak_zeta": float(speed.max()),
        "peak_zeta_dot": float(accel.max()),
        "peak_zeta_dot_t": float(plan.time[accel.argmax()]),
        "peak_thrust_demand_N": float(thrust.max()),
        "peak_thrust_demand_t": float(plan.time[thrust.argmax()]),
        "peak_torque_demand_Nm": float(torque.max()),
        "samples_beyond_thrust_bound": int((thrust > BOUNDS[0]).sum()),
        "max_error_position_mm": float(1e3 * plan.error_position.max()),
        "max_error_orientation_deg": float(np.degrees(plan.error_orientation.max())),
        "pitch_range_deg": np.degrees([plan.xi[:, 4].min(), plan.xi[:, 4].max()]).tolist(),
        **{k: float(v) for k, v in plan.integrals().items()},
    }


def line(label: str, row: dict[str, Any]) -> str:
    return (
        f"{label:44s} {row['status']:8s} sigma_min {row['sigma_min_after_1s']:.1e} "
        f"cut {row['samples_under_normal_cut_after_1s']:3d}  |zeta_dot| "
        f"{row['peak_zeta_dot']:7.3f} @ {row['peak_zeta_dot_t']:5.2f} s  thrust "
        f"{row['peak_thrust_demand_N']:7.1f} N ({row['samples_beyond_thrust_bound']} > 60)  "
        f"e {row['max_error_position_mm']:.3f} mm {row['max_error_orientation_deg']:.1e} deg"
    )


def figure(model: uvms_opt.UVMSModel, plans: dict[str, Plan], path: Path) -> None:
    """||ζ̇_d||, the thrust demand and q1 around the crossing, per evaluation."""
    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    n_thr = model.thrusters.n_inputs - model.n_joints
    for label, plan in plans.items():
        tau = [
            model.inverse_dynamics(x, z, a)
            for x, z, a in zip(plan.xi, plan.zeta, plan.zeta_dot, strict=True)
        ]
        thrust = np.abs(np.array(tau) @ model.thrusters.B_pinv.T)[:, :n_thr].max(1)
        axes[0].semilogy(plan.time, np.linalg.norm(plan.zeta_dot, axis=1), label=label)
        axes[1].plot(plan.time, thrust, label=label)
        axes[2].plot(plan.time, np.degrees(plan.xi[:, 6]), label=label)
    axes[1].axhline(BOUNDS[0], color="k", lw=0.8, ls=":")
    axes[0].set_ylabel("||ζ̇_d|| [rad/s², m/s²]")
    axes[1].set_ylabel("max |B⁺(M*ζ̇_d + n*)| [N]")
    axes[2].set_ylabel("q1 [deg]")
    axes[2].set_xlabel("t [s]")
    axes[2].set_xlim(26.0, 36.0)
    axes[2].set_ylim(-1.5, 2.0)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.suptitle("c2 on the crossing path: the closed form through q1 = 0")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="JSON file to write")
    parser.add_argument("--figure", type=Path, default=None, help="PNG of the crossing (c2)")
    args = parser.parse_args()
    model = uvms_opt.load_model()
    evals = evaluations()
    out: dict[str, Any] = {
        "command": "python analysis/q1_crossing.py --out docs/data/q1_crossing.json "
        "--figure docs/figures/q1_crossing.png",
        "crossing_path": {
            "waypoints_offset_m": [list(w) for w in CROSSING_WAYPOINTS],
            "blend_radius_m": CROSSING_BLEND,
            "phases_s": list(CROSSING_PHASES),
        },
        "bounds": {"thrust_N": BOUNDS[0], "torque_Nm": BOUNDS[1]},
        "crossing": [],
        "paper": [],
        "static_roll": [],
    }
    trajectory = crossing_trajectory(model)
    shown: dict[str, Plan] = {}
    for variant in VARIANTS:
        config = PlannerConfig.from_scenario(load_scenario("line"), variant=variant)
        config = config.with_trajectory(trajectory)
        for label, ev in evals.items():
            plan, resolver = plan_with(model, config, ev)
            row = {"variant": variant, "evaluation": label, **measure(model, plan, resolver)}
            out["crossing"].append(row)
            print(line(f"crossing {variant} {label}", row), flush=True)
            if variant == "c2" and label in ("normal_equations", "svd", "damped 0.01 exact"):
                shown[label] = plan
    for scenario in ("line", "circle"):
        for variant in VARIANTS:
            config = PlannerConfig.from_scenario(load_scenario(scenario), variant=variant)
            reference = None
            for label, ev in evals.items():
                plan, resolver = plan_with(model, config, ev)
                reference = plan if reference is None else reference
                k = min(len(plan.time), len(reference.time))
                change = np.abs(plan.xi[:k] - reference.xi[:k]).max(0)
                row = {
                    "scenario": scenario, "variant": variant, "evaluation": label,
                    **measure(model, plan, resolver),
                    "max_change_xi_vs_normal_equations": change.tolist(),
                    "max_change_zeta_vs_normal_equations": float(
                        np.abs(plan.zeta[:k] - reference.zeta[:k]).max()
                    ),
                }  # fmt: skip
                out["paper"].append(row)
                print(
                    line(f"{scenario} {variant} {label}", row)
                    + f"  dxi {change.max():.1e} (coord {change.argmax()})",
                    flush=True,
                )
    for scenario in ("line", "circle"):
        for variant in ("pinv", "c1"):
            config = PlannerConfig.from_scenario(
                load_scenario(scenario), variant=variant, roll="static"
            )
            for label, ev in evals.items():
                plan, resolver = plan_with(model, config, ev)
                row = {"scenario": scenario, "variant": variant, "evaluation": label,
                       **measure(model, plan, resolver)}  # fmt: skip
                out["static_roll"].append(row)
                print(line(f"static {scenario} {variant} {label}", row), flush=True)
    out["closed_loop"] = []
    closed_evals = {k: evals[k] for k in ("normal_equations", "svd")}
    cases = {
        "crossing": load("line").with_trajectory(trajectory),
        "line": load("line"),
        "circle": load("circle"),
    }
    for path_name, scenario in cases.items():
        extra = {"damped 0.01 exact": evals["damped 0.01 exact"]} if path_name == "crossing" else {}
        for controller, variant in METHODS:
            for label, ev in {**closed_evals, **extra}.items():
                row = {
                    "path": path_name, "method": f"{controller}_{variant}", "evaluation": label,
                    **closed_loop(scenario, controller, variant, ev),
                }  # fmt: skip
                out["closed_loop"].append(row)
                print(
                    f"closed loop {path_name} {row['method']} {label}: "
                    + " ".join(f"{k} {row[k]:.6g}" for k in CLOSED_LOOP_KEYS),
                    flush=True,
                )
    if args.out is not None:
        atomic_write_json(args.out, out)
    if args.figure is not None:
        figure(model, shown, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
