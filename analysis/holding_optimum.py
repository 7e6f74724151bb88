"""How much energy the holding configuration can save on the line, and what it costs in tracking.

``python analysis/holding_optimum.py [--out docs/data/holding_optimum.json]``.

1. The static optimum: the configuration ξ* that minimizes the weighted
   holding force ``‖W_h B⁺(g*(ξ) − J_p(ξ)ᵀ f_E)‖²`` of the payload f_E (the
   scenario's net weight at the end-effector, known here) with the
   end-effector at its initial pose, the joints 5° inside their limits, the
   holding joint torques within ±2.5 N·m and |θ| ≤ a pitch limit (SLSQP from
   ten starts). This is the best any holding task can aim for.
2. proposed_c2 *started* at ξ* (plant and plan; the end-effector path is the
   same, since ξ* has the initial end-effector pose), against proposed_c2 from
   the shipped initial state — an upper bound on the saving without any
   transition cost — with the shipped EKF (a disturbance state on the payload's
   channels), with its ``model_error`` at 0.3 and 3 (the estimator's process
   noise sets how much sensor noise reaches the command, which is most of the
   energy at a given tracking), with the exact state (no estimator), with the
   plain EKF shipped before, and with a disturbance state on every channel.
3. The sensors taken apart (docs/model.md §11: each measured coordinate has a constant
   offset, the "mean", and a Gaussian σ): the shipped filter with the offsets
   only, with the σ only, and with ideal sensors. Each start also records the
   end-effector bias the offsets alone cause through the forward kinematics
   (``offset_bias``: p_E(ξ + mean) − p_E(ξ), NED [m]), and each run its mean
   end-effector error ``mean_ee_error`` (true − reference, NED [m]): the
   controller puts the *estimated* end-effector on the path, so with ideal
   tracking the true one sits at −offset_bias, and a configuration's own
   tracking error either cancels part of that or adds to it.

Prints one line per run and writes every row (docs/results.md, "Energy").
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from uvms_opt.io import atomic_write_json
from uvms_opt.model.parameters import load_parameters
from uvms_opt.model.rotations import rotation_log
from uvms_opt.model.uvms import UVMSModel
from uvms_opt.sim import build_method, ideal_plant, load, metrics

_IDEAL_SENSORS = ideal_plant()["sensors"]  # every offset and σ at zero
VARIANTS = {  # label: (scenario changes, estimator)
    "shipped filter": ({}, "ekf"),
    **{f"shipped filter, model_error {me}": ({"estimator": {"model_error": me}}, "ekf")
       for me in (0.3, 3.0)},
    "exact state": ({}, "exact"),
    "plain EKF, model_error 1.0": ({"estimator": {"augment": False, "model_error": 1.0}}, "ekf"),
    "every channel, model_error 0.1, disturbance_time 60 s": (
        {"estimator": {"disturbance_channels": "all", "model_error": 0.1,
                       "disturbance_time": 60.0}}, "ekf"),
    "offsets only (σ 0)": ({"sensors": {k: v for k, v in _IDEAL_SENSORS.items()
                                        if "sigma" in k}}, "ekf"),
    "σ only (offsets 0)": ({"sensors": {k: v for k, v in _IDEAL_SENSORS.items()
                                        if "mean" in k}}, "ekf"),
    "ideal sensors": ({"sensors": _IDEAL_SENSORS}, "ekf"),
}  # fmt: skip
PITCH_LIMITS_DEG = (0.0, 3.0, 6.0, 10.0)
JOINT_WEIGHTS = (1.0, 5.0, 20.0)
TORQUE_LIMIT = 2.5  # [N·m] on the holding joint torques
JOINT_MARGIN = np.radians(5.0)


def static_optimum(model: UVMSModel, f_E: np.ndarray, pitch_limit: float, w_joint: float):
    """ξ* and its holding force (module docstring, step 1)."""
    nominal = model.with_options(damping=False, lift=False)
    th = model.thrusters
    xi0, _ = model.initial_state()
    pose0 = model.forward_kinematics(xi0)
    zero = np.zeros(model.n_dof)
    w = np.r_[np.ones(th.n_thrusters), np.full(th.n_joints, w_joint)]

    def hold(x):
        return th.B_pinv @ (nominal.bias_forces(x, zero) - model.jacobian(x)[:3].T @ f_E)

    def pose_error(x):
        p = model.forward_kinematics(x)
        return np.r_[p[:3, 3] - pose0[:3, 3], rotation_log(pose0[:3, :3].T @ p[:3, :3])]

    joints = model.params.manipulator.joints
    bounds = [(None, None)] * 3 + [(0.0, 0.0), (-pitch_limit, pitch_limit), (None, None)]
    bounds += [(j.lower + JOINT_MARGIN, j.upper - JOINT_MARGIN) for j in joints]
    constraints = [
        {"type": "eq", "fun": pose_error},
        {"type": "ineq", "fun": lambda x: TORQUE_LIMIT - np.abs(hold(x)[th.n_thrusters :])},
    ]
    best = None
    starts = [xi0] + [xi0 + np.r_[np.zeros(7), d2, d3] for d2 in (-1, -0.5, 0.5)
                      for d3 in (-1, 0.5, 1)]  # fmt: skip
    for x0 in starts:
        r = minimize(lambda x: float(((w * hold(x)) ** 2).sum()), x0, bounds=bounds,
                     constraints=constraints, method="SLSQP", options={"maxiter": 500})  # fmt: skip
        ok = np.abs(pose_error(r.x)).max() < 1e-7
        ok = ok and np.abs(hold(r.x)[th.n_thrusters :]).max() <= TORQUE_LIMIT + 1e-6
        if ok and (best is None or r.fun < best.fun):
            best = r
    if best is None:
        return None, None
    return best.x, hold(best.x)


def run_c2(changes: dict, xi_start: np.ndarray | None, estimator: str = "ekf") -> dict:
    """proposed_c2 on the line, from ``xi_start`` (None: the shipped initial state)."""
    scenario = load("line", changes)
    start = None if xi_start is None else (xi_start.copy(), np.zeros(xi_start.shape[0]))
    method = build_method(scenario, "c2", "proposed", estimator=estimator, initial_state=start)
    r = method.run()
    m = metrics(r)
    keys = ("iae_pos", "iae_ori", "energy", "time_at_bound", "max_thrust_demand")
    mean_error = (r.ee_position - r.ee_reference).mean(axis=0)
    return {k: m[k] for k in keys} | {"mean_ee_error": mean_error.tolist(), "status": r.status}


def offset_bias(model: UVMSModel, xi: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """p_E(ξ + mean) − p_E(ξ) (3,) [m], NED: the end-effector bias of the sensors' offsets."""
    return model.end_effector_pose(xi + mean)[1] - model.end_effector_pose(xi)[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="JSON file to write")
    args = parser.parse_args()
    model = UVMSModel(load_parameters())
    line = load("line")
    f_E = np.array([0.0, 0.0, line.plant.payload_net_weight])
    mean = line.sensors.noise.mean
    rows = []
    base = {v: run_c2(ch, None, est) for v, (ch, est) in VARIANTS.items()}
    bias = offset_bias(model, model.initial_state()[0], mean).tolist()
    for v, m in base.items():
        rows.append({"start": "shipped", "variant": v, "offset_bias": bias, **m})
        print(f"shipped start, {v}: IAE_pos {m['iae_pos']:.3f} energy {m['energy']:.0f}",
              flush=True)  # fmt: skip
    n = len(PITCH_LIMITS_DEG) * len(JOINT_WEIGHTS)
    i = 0
    for pitch in PITCH_LIMITS_DEG:
        for wj in JOINT_WEIGHTS:
            i += 1
            x, f = static_optimum(model, f_E, np.radians(pitch), wj)
            if x is None:
                print(f"[{i}/{n}] pitch ≤ {pitch}°, w_joint {wj}: no optimum found", flush=True)
                continue
            opt = {"pitch_limit_deg": pitch, "joint_weight": wj, "xi": x.tolist(),
                   "holding_force": f.tolist(), "holding_sq": float(f @ f),
                   "offset_bias": offset_bias(model, x, mean).tolist()}  # fmt: skip
            for v, (ch, est) in VARIANTS.items():
                m = run_c2(ch, x, est)
                saving = 100.0 * (1.0 - m["energy"] / base[v]["energy"])
                rows.append({"start": "optimum", "variant": v, **opt, **m,
                             "saving_pct": saving})  # fmt: skip
                print(
                    f"[{i}/{n}] pitch ≤ {pitch:4.1f}°, w_joint {wj:4.1f}: ‖F_h‖² {f @ f:6.1f} "
                    f"(θ {np.degrees(x[4]):5.1f}°, q2 {np.degrees(x[7]):6.1f}°, "
                    f"q3 {np.degrees(x[8]):6.1f}°, Δx {x[0]:.3f} m) {v}: "
                    f"IAE_pos {m['iae_pos']:.3f} energy {m['energy']:.0f} ({saving:5.1f} % less "
                    f"than the shipped start)",
                    flush=True,
                )
    if args.out is not None:
        command = f"python analysis/holding_optimum.py --out {args.out}"
        atomic_write_json(args.out, {"command": command, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
