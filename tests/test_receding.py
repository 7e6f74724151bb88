"""The receding-horizon planner ``rhc`` (uvms_opt.planning.trajopt.receding, docs/receding.md).

The 4 s line of docs/data/trajopt_line4s.toml and a few updates only, to keep
the module well under a minute on one core.
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from uvms_opt.exceptions import ParameterError
from uvms_opt.planning.tasks import Configuration
from uvms_opt.planning.trajopt import (
    RecedingSettings,
    TrajoptPlanner,
    TrajoptSettings,
    build_receding_horizon,
)
from uvms_opt.planning.trajopt.problem import TrajoptProblem
from uvms_opt.planning.trajopt.receding import disturbance_split
from uvms_opt.sim import load, metrics, nominal_model, simulate
from uvms_opt.sim.storage import save_run

LINE4S = Path(__file__).resolve().parents[1] / "docs" / "data" / "trajopt_line4s.toml"


def _horizon(**changes):
    scenario = load(LINE4S)
    model = nominal_model(scenario)
    xi0 = model.initial_state()[0]
    trajopt = TrajoptSettings.from_table(scenario.table["planner"].get("trajopt"))
    rh = build_receding_horizon(model, scenario.planner, trajopt, RecedingSettings(**changes),
                                xi0)  # fmt: skip
    return scenario, model, xi0, trajopt, rh


def _payload_estimate(model, xi, weight):
    """δ̂ of a payload of net weight ``weight`` [N] at the end-effector: J_pᵀ [0, 0, W]."""
    _, _, J = model.pose_and_jacobian(xi)
    return J[:3].T @ np.array([0.0, 0.0, weight])


@pytest.fixture(scope="module")
def run_with_payload():
    """Two updates (k = 25, 50) fed a payload's δ̂; the windows before and after each."""
    scenario, model, _, _, rh = _horizon(disturbance="end_effector")
    weight = scenario.plant.payload_net_weight
    windows, states, delta = [rh.window], [], np.zeros(9)
    for k in range(51):
        p = rh.reference(k, float(rh.time[k]), delta)
        states.append(p)
        if rh.window is not windows[-1]:
            windows.append(rh.window)
        delta = _payload_estimate(model, p.xi, weight)
    return rh, windows, states, weight


def test_first_window_is_the_trajopt_plan_over_it():
    # the first window is the whole-path planner's problem over [0, W] on the nominal
    # model (no payload declared, δ̂ = 0 at t = 0), warm-started from c1 alike
    scenario, model, xi0, trajopt, rh = _horizon(window=2.0)
    plan = TrajoptPlanner(model, scenario.planner, trajopt, (0.0, 0.0), xi0).run(xi0, 2.0)
    first = rh.updates[0]
    assert first.accepted and first.status == "ok" and first.sqp_status == plan.sqp_status
    assert rh.window.xi.shape == plan.xi.shape == (101, 9)
    np.testing.assert_allclose(rh.window.xi, plan.xi, atol=1e-9)
    np.testing.assert_allclose(rh.window.zeta, plan.zeta, atol=1e-9)
    np.testing.assert_allclose(rh.window.zeta_dot, plan.zeta_dot, atol=1e-9)


def test_an_update_continues_xi_d_and_zeta_d(run_with_payload):
    rh, windows, states, weight = run_with_payload
    assert [u.step for u in rh.updates] == [0, 25, 50]
    assert [u.status for u in rh.updates] == ["ok", "ok", "ok"]
    assert len(windows) == 3  # each accepted update replaced the window
    for k, (old, new) in zip((25, 50), pairwise(windows), strict=True):
        j = k - round(old.start / rh.dt)
        assert new.start == pytest.approx(rh.time[k])
        # the new window starts at the old one's ξ_d and ζ_d = J_ξ ξ̇ at t_k
        np.testing.assert_allclose(new.xi[0], old.xi[j], atol=1e-9)
        np.testing.assert_allclose(new.zeta[0], old.zeta[j], atol=1e-9)
        # and the loop is handed the new window from that period on
        np.testing.assert_array_equal(states[k].xi, new.xi[0])
        np.testing.assert_array_equal(states[k].zeta, new.zeta[0])
        # the payload's weight read from δ̂ as a force at the end-effector (δ̂ the mean
        # of the period's estimates, each at its own configuration: within 2 %)
        assert rh.updates[k // 25].ee_force_down == pytest.approx(weight, rel=0.02)
        # it changed the plan: the window carries the weight the first one did not know
        assert np.abs(new.xi[-1] - old.xi[min(j + new.xi.shape[0] - 1, old.xi.shape[0] - 1)]
                      ).max() > 1e-4  # fmt: skip
    # between the updates the samples are the window's, every period clean
    assert all(p.status == "ok" for p in states)
    np.testing.assert_array_equal(states[30].xi, windows[1].xi[5])


def test_a_rejected_update_keeps_the_window_and_says_why():
    # one SQP iteration from the warm start is no KKT point: with accept = "optimal"
    # the update is rejected, the previous window kept, and that period says why
    _, _, _, _, rh = _horizon(window=2.0, max_iterations=1, accept="optimal")
    assert rh.updates[0].status == "ok"  # the first window has the trajopt iteration cap
    before = rh.window
    states = [rh.reference(k, float(rh.time[k]), np.zeros(9)) for k in range(27)]
    assert rh.window is before
    assert states[25].status == "max_iterations"
    assert states[24].status == states[26].status == "ok"
    np.testing.assert_array_equal(states[26].xi, before.xi[26])  # the old window, sampled
    u = rh.updates[1]
    assert not u.accepted and u.status == "max_iterations" and u.iterations == 1
    assert u.message.startswith("rhc: max_iterations")
    summary = rh.summary()
    assert summary["n_updates"] == 1 and summary["n_accepted"] == 0
    assert summary["statuses"] == {"max_iterations": 1}
    assert rh.status_note().startswith("rhc: 1 of 1 updates rejected (max_iterations first")


def test_past_the_window_the_reference_goes_on_and_says_so():
    # every update rejected: the first 2 s window runs out at t = 2 s; past it the loop
    # gets the window's continuation (closed-loop inverse kinematics of the task)
    _, model, _, _, rh = _horizon(window=2.0, max_iterations=1, accept="optimal")
    states = [rh.reference(k, float(rh.time[k]), np.zeros(9)) for k in range(rh.time.size)]
    assert [u.accepted for u in rh.updates] == [True, False, False, False, False, False, False]
    assert states[100].status == rh.updates[4].status != "ok"  # an update's period: its own
    assert states[99].status == "ok"
    assert {p.status for p in states[101:]} - {u.status for u in rh.updates} == {"window_exhausted"}
    # no jump in ξ_d at the window's end (two periods apart), ζ_d within a few cm/s
    # (the continuation's task velocity is re-solved), and on the end-effector path to
    # 1 mm after it
    assert np.abs(states[101].xi - states[99].xi).max() < 0.02
    assert np.abs(states[101].zeta - states[99].zeta).max() < 0.05
    planner = rh.planner
    for k in (101, 150, 200):
        conf = Configuration.of(model, states[k].xi)
        assert np.linalg.norm(planner.primary.compute_error(conf, float(rh.time[k]))[:3]) < 1e-3
    np.testing.assert_array_equal(states[150].zeta_dot, 0.0)


def test_final_rest_ends_the_window_that_reaches_the_horizon_at_rest():
    # final_rest of [planner.trajopt] is the plan's end: the window that reaches the
    # horizon's end (from t = 1.5 s: 2.5 s left < W + min_window, stretched to it) ends
    # at rest; one that stops short of it (the first, [0, 2] s) keeps its end free
    scenario, model, xi0, trajopt, _ = _horizon()
    rest = trajopt.with_changes(final_rest=True)
    rh = build_receding_horizon(model, scenario.planner, rest,
                                RecedingSettings(window=2.0), xi0)  # fmt: skip
    assert rh.window.problem.xi_dot_final is None
    assert np.abs(rh.window.zeta[-1]).max() > 1e-3  # not at rest at 2 s, mid-path
    for k in range(76):
        rh.reference(k, float(rh.time[k]), np.zeros(9))
    assert [u.window for u in rh.updates] == [2.0, 2.0, 2.0, 2.5]
    assert [u.status for u in rh.updates] == ["ok"] * 4
    assert rh.window.start == pytest.approx(1.5)
    np.testing.assert_array_equal(rh.window.problem.xi_dot_final, 0.0)
    assert rh.window.time[-1] == pytest.approx(4.0)
    np.testing.assert_allclose(rh.window.zeta[-1], 0.0, atol=1e-9)


@pytest.mark.parametrize("recovery", ["none", "relax"])
def test_an_infeasible_first_qp_is_rejected_or_relaxed_to_the_warm_start(recovery):
    # δ̂ asks joint 2 for 2.5 N·m more than the first window planned: from its start
    # the update's first QP cannot keep τ_m2 within its bound. ``none`` rejects it;
    # ``relax`` widens the rows the warm start leaves to it and says so
    _, _, _, _, rh = _horizon(window=2.0, recovery=recovery)
    first = rh.window
    delta = np.zeros(9)
    delta[7] = -2.5
    states = [rh.reference(k, float(rh.time[k]), delta if k else np.zeros(9)) for k in range(26)]
    u = rh.updates[1]
    if recovery == "none":
        assert not u.accepted and u.status == states[25].status == "infeasible"
        assert "rows of least slack: effort tau_m2 at t = 0.00 s" in u.message
        assert rh.window is first
        return
    assert u.accepted and u.status == states[25].status == "relaxed"
    assert u.message.startswith("rhc: bounds relaxed to the warm start: effort tau_m2")
    assert rh.window is not first and u.max_bound_violation <= 1e-3
    problem = rh.window.problem
    bound = TrajoptProblem(problem.model, problem.trajectory, problem.settings, problem.xi0,
                           problem.spline.duration)  # fmt: skip
    wider = (problem.upper > bound.upper + 1e-12) | (problem.lower < bound.lower - 1e-12)
    n = problem.rows_per_point
    assert not wider.reshape(-1, n)[1:, :6].any()  # the task's rows never (t = 0: lifted)
    assert "effort tau_m2 at t = 0.00 s" in [problem.row_labels()[i] for i in np.flatnonzero(wider)]
    assert rh.summary()["statuses"] == {"relaxed": 1}


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("period", 0, "planner.rhc.period: must be in [1, 100000]"),
        ("period", 2.5, "planner.rhc.period: expected an integer"),
        ("window", -1.0, "planner.rhc.window: must be in [0.2, 600]"),
        ("max_iterations", True, "planner.rhc.max_iterations: expected an integer"),
        ("min_window", 5.0, "planner.rhc.min_window: must be in [0.1, window = 4]"),
        ("feasibility_tolerance", float("nan"), "planner.rhc.feasibility_tolerance"),
        ("disturbance", "payload", "planner.rhc.disturbance: expected one of"),
        ("accept", "any", "planner.rhc.accept: expected one of ['optimal', 'feasible']"),
        ("continuity", "jerk", "planner.rhc.continuity: expected one of"),
        ("no_such_key", 1, "planner.rhc.no_such_key: unknown key"),
    ],
)
def test_bad_settings_are_refused_at_load_naming_the_field(key, value, needle):
    with pytest.raises(ParameterError) as info:
        load("line", {"planner": {"rhc": {key: value}}})
    assert needle in str(info.value)
    assert len(str(info.value).splitlines()) == 1


def test_a_window_an_update_cannot_land_in_is_refused():
    scenario = load("line", {"planner": {"rhc": {"window": 1.2, "period": 25, "min_window": 1.0}}})
    with pytest.raises(ParameterError) as info:
        simulate(scenario, "rhc")
    assert "planner.rhc.window: must be ≥ period · dt + min_window = 1.5 [s]" in str(info.value)


def test_generalized_holds_the_mean_estimate_since_the_last_update():
    _, model, xi0, _, rh = _horizon(window=2.0)  # the default reading
    assert rh.settings.disturbance == "generalized"
    d = _payload_estimate(model, xi0, 9.81) + np.r_[0.0, 0.0, 3.0, np.zeros(6)]
    for k in range(26):  # k = 0 is handed δ̂ = 0 (no estimate yet); 1 … 25 are d
        rh.reference(k, float(rh.time[k]), np.zeros(9) if k == 0 else d)
    u = rh.updates[1]
    assert u.step == 25 and u.ee_force_down == 0.0
    np.testing.assert_allclose(u.disturbance, d, atol=1e-12)


def test_disturbance_split_reads_a_payload_as_its_weight():
    model = nominal_model(load("line"))
    xi = model.initial_state()[0]
    f_z, rest = disturbance_split(model, xi, _payload_estimate(model, xi, 9.81))
    assert f_z == pytest.approx(9.81, rel=1e-9)
    np.testing.assert_allclose(rest, 0.0, atol=1e-9)


def test_offline_plan_is_the_loop_with_no_estimate():
    _, _, _, _, rh = _horizon(window=2.0, period=50)
    plan = rh.offline_plan()
    assert plan.variant == "rhc" and plan.xi.shape == (201, 9)
    assert [u.step for u in plan.updates] == [0, 50, 100, 150]
    # each period's sample is the window's at that time: the same as the loop's
    other = _horizon(window=2.0, period=50)[-1]
    loop = np.array([other.reference(k, float(t), np.zeros(9)).xi for k, t in enumerate(rh.time)])
    np.testing.assert_array_equal(plan.xi, loop)
    record = plan.summary()["rhc"]
    assert record["n_updates"] == 3 and record["settings"]["period"] == 50
    ok = all(u.accepted for u in plan.updates)
    assert (plan.status == "ok") == (ok and plan.clearance is not None and plan.clearance.ok)
    assert plan.error_position.max() <= 1e-3 or plan.status == "degraded"


def test_proposed_rhc_runs_through_the_harness_and_repeats_from_its_record(tmp_path):
    from uvms_opt.sim.compare import parse_method

    assert parse_method("proposed_rhc") == ("proposed", "rhc", "pinv")
    scenario = load(
        LINE4S, {"duration": 1.5, "planner": {"rhc": {"window": 1.5, "min_window": 0.5}}}
    )
    first = simulate(scenario, "rhc")
    assert first.method == "proposed_rhc"
    assert first.config["components"]["planner"] == "rhc"
    statuses = set(first.planner_status.astype(str))
    assert first.status == "ok", first.message
    assert statuses == {"ok"}
    _, js = save_run(first, tmp_path)
    rec = json.loads(js.read_text())
    assert rec["scenario"]["planner"]["rhc"] == {"window": 1.5, "min_window": 0.5}
    again = simulate(load(js), **rec["components"])
    assert again.method == "proposed_rhc"
    for key in ("iae_pos", "iae_ori", "energy", "max_thrust"):
        assert metrics(again)[key] == pytest.approx(rec["metrics"][key], rel=1e-12), key


def test_proposed_rhc_in_a_campaign_and_its_row_repeats(tmp_path):
    from uvms_opt.campaign import SerialExecutor, run_campaign
    from uvms_opt.io import read_json

    short = {"duration": 1.0, "planner": {"rhc": {"window": 1.0, "min_window": 0.5}}}
    res = run_campaign(load(LINE4S, short), ["proposed_rhc"], 1, SerialExecutor(), tmp_path,
                       seed=3)  # fmt: skip
    assert res.n_run == 1
    for row in res.rows:
        assert row["method"] == "proposed_rhc" and row["status"] == "ok", row
        path = tmp_path / "runs" / f"{row['index']:05d}_{row['method']}.json"
        assert read_json(path)["components"]["planner"] == "rhc"
        again = metrics(simulate(load(path), "rhc"))
        assert again["energy"] == row["energy"] and again["iae_pos"] == row["iae_pos"]
