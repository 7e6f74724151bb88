"""A plan's status follows the run-status rule: an HQP plan with unclean steps is degraded."""

from __future__ import annotations

import json

import numpy as np

from uvms_opt.cli import main
from uvms_opt.planning import Constraint, HierarchicalPlanner, Limit, build_hqp_planner
from uvms_opt.sim import load, nominal_model

_POLY = """name = "poly"
base = "line"
duration = 3
[trajectory]
kind = "polyline"
waypoints = [[0.3, 0, 0], [0.3, 0.2, 0], [0.3, 0.2, 0.2]]
blend_radius = 0.05
accel_time = 1.0
cruise_time = 1.0
decel_time = 1.0
"""


class _Contradiction(Limit):
    """ζ_0 ≤ −0.01 and −ζ_0 ≤ −0.01: infeasible at every step, relaxed by slacks."""

    name = "contradiction"

    def __init__(self, n_dof: int) -> None:
        self.n_dof = n_dof

    def compute_qp_inequalities(self, step):
        G = np.zeros((2, self.n_dof))
        G[0, 0], G[1, 0] = 1.0, -1.0
        return Constraint(G=G, h=np.array([-0.01, -0.01]), labels=("upper", "lower"))


def test_an_hqp_plan_with_relaxed_steps_is_degraded_with_counts() -> None:
    sc = load("line", {"duration": 0.2})
    model = nominal_model(sc)
    shipped = build_hqp_planner(model, sc.planner, sc.hqp)
    planner = HierarchicalPlanner(
        model, levels=shipped.levels, limits=[*shipped.limits, _Contradiction(model.n_dof)],
        dt=sc.dt,
    )  # fmt: skip
    plan = planner.run(duration=0.2)
    assert set(plan.statuses) == {"relaxed"}
    assert plan.status == "degraded" and not plan.ok
    assert plan.message == "11 of 11 HQP steps relaxed"
    s = plan.summary()
    assert s["status"] == "degraded"
    assert s["hqp_steps"] == {"n_steps": 11, "n_relaxed": 11, "n_infeasible": 0, "n_failed": 0}
    assert set(s["relaxed_rows"].values()) == {11}
    assert s["max_slack"] > 0.0 and "max_relaxation" not in s
    # the shipped stack on the line relaxes nothing: ok, no message
    clean = shipped.run(duration=0.2)
    assert clean.status == "ok" and clean.message == "" and clean.summary()["relaxed_rows"] == {}


def test_plan_cli_exits_1_on_a_degraded_hqp_plan(tmp_path, capsys) -> None:
    src = tmp_path / "poly.toml"
    src.write_text(_POLY)
    out = tmp_path / "out"
    assert main(["plan", "--scenario", str(src), "--planner", "hqp", "--out", str(out)]) == 1
    s = json.loads((out / "plan.json").read_text())["plan"]
    relaxed = s["hqp_statuses"]["relaxed"]
    assert relaxed > 0 and s["status"] == "degraded"
    assert s["hqp_steps"]["n_relaxed"] == relaxed
    # the relaxation here is widening (slack 0): the rows say which
    assert sum(s["relaxed_rows"].values()) >= relaxed
    printed = capsys.readouterr().out
    assert f"hqp: degraded ({relaxed} of {s['hqp_steps']['n_steps']} HQP steps relaxed)" in printed
