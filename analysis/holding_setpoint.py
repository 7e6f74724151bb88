"""A set-point holding task on the line: an upper bound of what a holding task reaches online.

``python analysis/holding_setpoint.py [--out docs/data/holding_setpoint.json]``, after
``python analysis/holding_optimum.py --out docs/data/holding_optimum.json`` (it reads
the optima from there).

An upper-bound check of a holding task that tracks the static optimum as a
set-point instead of descending the holding force (``planning/tasks/holding.py``,
*Energy*). The optimum is taken as known (the payload known, the optima of
``holding_optimum.py`` with joint weight 20); the holding level's rows are
replaced by ``θ̇ = −(θ − θ*)/T`` and ``q̇2 = −(q2 − q2*)/T`` (a task of
one's own in the shipped stack, :class:`SetpointHolding`), which the
end-effector task above completes (x, z and q3 follow). The ψ, q1 anchor rows
and the level's place (1, above the coordination task) stay as shipped, the
damping is off. The actuator rows' holding-force correction then carries these
rows scaled by Δt/F_max (3·10⁻⁴): negligible. proposed_hqp_qp starts from the
shipped configuration; the saving is against proposed_c2 with the same
sensors. Prints one line per run and writes every row (docs/results.md,
"Energy").
"""

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from energy_tasks import IDEAL_SENSORS

from uvms_opt.io import atomic_write_json
from uvms_opt.planning.hqp import HierarchicalPlanner, hqp_metric, shipped_stack
from uvms_opt.planning.limits import ActuatorLimit
from uvms_opt.planning.planner import build_tasks
from uvms_opt.planning.tasks import HoldingTask
from uvms_opt.sim import build_method, load, metrics, nominal_model, simulate

OPTIMA = Path("docs/data/holding_optimum.json")
PITCH_LIMITS_DEG = (3.0, 6.0, 10.0)
TIMES = (2.0, 5.0)  # T [s]
TARGETS = (4, 7)  # θ and q2 in ξ
KEYS = ("iae_pos", "iae_ori", "energy", "time_at_bound", "max_thrust_demand")


class SetpointHolding(HoldingTask):
    """The holding task with rows toward ξ* on θ, q2 (``ζ_c = −(ξ_c − ξ*_c)/T``, whole ζ).

    A task of one's own through the public API: :meth:`force_rate` gives these
    rows in place of the holding force's rate, so the actuator limit carries
    them (scaled by Δt/F_max) as it carries the shipped task's; the weights,
    the anchor rows and the damping are the shipped holding task's.
    """

    def __init__(self, shipped: HoldingTask, xi_star: np.ndarray, T: float) -> None:
        super().__init__(shipped.model, shipped.time, shipped.joint_weight, shipped.damping,
                         shipped.anchor, shipped.anchor_weight, shipped.rcond)  # fmt: skip
        self.xi_star, self.T = np.asarray(xi_star, dtype=float), float(T)

    def force_rate(self, step):  # noqa: D102
        a = np.zeros((self.model.thrusters.n_inputs, step.size))
        b = np.zeros(a.shape[0])
        for k, c in enumerate(TARGETS):
            a[k, c] = 1.0
            b[k] = -(step.xi[c] - self.xi_star[c]) / self.T
        return a, b


def setpoint_planner(scenario, xi_star: np.ndarray, T: float) -> HierarchicalPlanner:
    """The scenario's online HQP (c1's tasks, ``[planner.hqp]``) with :class:`SetpointHolding`."""
    model = nominal_model(scenario)
    xi0 = model.initial_state()[0]
    config = replace(scenario.planner, variant="c1")
    s = scenario.hqp
    t = build_tasks(model, config, xi0)
    levels, limits = shipped_stack(model, t.primary, t.secondary, t.self_motion, s,
                                   hqp_metric(config))  # fmt: skip
    shipped = next(task for level in levels for task in level if isinstance(task, HoldingTask))
    hold = SetpointHolding(shipped, xi_star, T)
    levels = [[hold if task is shipped else task for task in level] for level in levels]
    limits = [ActuatorLimit(model, lim.margin, lim.headroom, hold)
              if isinstance(lim, ActuatorLimit) else lim for lim in limits]  # fmt: skip
    return HierarchicalPlanner(model, levels, limits, s, config.dt, t.roll)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="JSON file to write")
    args = parser.parse_args()
    optima = {
        r["pitch_limit_deg"]: np.array(r["xi"])
        for r in json.loads(OPTIMA.read_text())["rows"]
        if r["start"] == "optimum" and r["variant"] == "shipped filter"
        and r["joint_weight"] == 20.0
    }  # fmt: skip
    hqp = {"holding_level": 1, "holding_damping": 0.0}
    rows = []
    for sensors_name, sensors in (("specified", {}), ("ideal", IDEAL_SENSORS)):
        base = metrics(simulate(load("line", sensors), "c2", "proposed"))
        for pitch in PITCH_LIMITS_DEG:
            x = optima[pitch]
            for T in TIMES:
                scenario = load("line", {**sensors, "planner": {"hqp": hqp}})
                planner = setpoint_planner(scenario, x, T)
                r = build_method(scenario, planner, "proposed", "qp").run()
                m = metrics(r)
                row = {"sensors": sensors_name, "pitch_limit_deg": pitch, "T": T,
                       "target_deg": np.degrees(x[list(TARGETS)]).tolist(),
                       "final_deg": np.degrees(r.xi[-1, 3:]).tolist(), "status": r.status,
                       **{k: m[k] for k in KEYS}, "c2": {k: base[k] for k in KEYS},
                       "saving_pct": 100.0 * (1.0 - m["energy"] / base["energy"])}  # fmt: skip
                rows.append(row)
                print(
                    f"{sensors_name} sensors, {pitch:4.1f}° optimum, T {T} s: IAE_pos "
                    f"{m['iae_pos']:.3f} (c2 {base['iae_pos']:.3f}) energy {m['energy']:.0f} "
                    f"({row['saving_pct']:.1f} % less), final θ {row['final_deg'][1]:.1f}° "
                    f"q2 {row['final_deg'][4]:.1f}° (target {row['target_deg'][0]:.1f}°, "
                    f"{row['target_deg'][1]:.1f}°)",
                    flush=True,
                )
    if args.out is not None:
        command = f"python analysis/holding_setpoint.py --out {args.out}"
        atomic_write_json(args.out, {"command": command, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
