"""analysis/pareto.py: the Pareto front, the target's verdict and the generated table."""

import pytest
from analysis_scripts import analysis_module

from uvms_opt.doc_tables.pareto import render_pareto
from uvms_opt.exceptions import ParameterError


@pytest.fixture(scope="module")
def pareto():
    return analysis_module("pareto")


def test_the_front_keeps_exactly_the_non_dominated_points(pareto):
    pts = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (2.0, 2.0), (None, 0.0), (5.0, 1.0), (6.0, 1.0)]
    # (3, 3) is dominated by (2, 2); (6, 1) by (5, 1); equal points both stay; None on none
    assert pareto.pareto_front(pts) == [0, 1, 3, 5]


def _rows(label, energy, iae, within=True, start=0):
    return [
        {"index": start + i, "method": label, "status": "ok", "message": "", "energy": e,
         "iae_pos": a, "within_bounds": within, "max_thrust_demand": 40.0 + i,
         "max_torque_demand": 2.0 if within else 3.5}
        for i, (e, a) in enumerate(zip(energy, iae, strict=True))
    ]  # fmt: skip


def test_the_target_needs_less_energy_no_worse_iae_and_the_bounds(pareto):
    S = pareto.Setting
    settings = [
        S("proposed_c2", "c2", "closed form (41)"),
        S("proposed_a", "trajopt", "meets it"),
        S("proposed_b", "trajopt", "too little saving"),
        S("proposed_c", "trajopt", "worse tracking"),
        S("proposed_d", "trajopt", "out of the bounds"),
    ]
    ref_e, ref_i = [100.0, 110.0, 90.0, 105.0, 95.0], [1.0, 1.1, 0.9, 1.05, 0.95]
    rows = (
        _rows("proposed_c2", ref_e, ref_i)
        + _rows("proposed_a", [0.6 * e for e in ref_e], ref_i)
        + _rows("proposed_b", [0.8 * e for e in ref_e], ref_i)
        + _rows("proposed_c", [0.5 * e for e in ref_e], [1.2 * a for a in ref_i])
        + _rows("proposed_d", [0.5 * e for e in ref_e], ref_i, within=False)
    )
    changes = {s.label: {} for s in settings}
    rec = pareto.build_record("line", 1, 5, settings, changes, rows, "cmd", [], {})
    t = rec["target"]
    assert t["energy_max"] == pytest.approx(0.7 * 100.0) and t["iae_pos_max"] == 1.0
    assert t["met_by"] == ["proposed_a"]
    by = {e["label"]: e for e in rec["settings"]}
    assert by["proposed_a"]["energy_ratio"] == pytest.approx(0.6)
    assert by["proposed_d"]["bounds_held"] == 0.0 and not by["proposed_d"]["in_target"]
    assert by["proposed_d"]["max_torque_demand_median"] == 3.5  # the bound it leaves
    assert by["proposed_a"]["max_thrust_demand_median"] == 42.0
    # the front ignores the bounds: d (half the energy, the same IAE) dominates every other
    assert rec["pareto_front"] == ["proposed_d"] and not by["proposed_a"]["on_front"]
    text = render_pareto(rec)
    assert "met by `proposed_a`." in text and text.count("\n| `proposed_") == 5


def test_the_reference_must_be_among_the_settings(pareto):
    S = pareto.Setting
    with pytest.raises(ParameterError, match="reference"):
        pareto.build_record("line", 1, 1, [S("proposed_a", "c1", "x")], {"proposed_a": {}},
                            _rows("proposed_a", [1.0], [1.0]), "cmd", [], {})  # fmt: skip


def test_an_unknown_setting_is_refused_with_the_known_ones(pareto):
    settings, _ = pareto.default_settings(rhc=False)
    with pytest.raises(ParameterError, match="is not a setting"):
        pareto.select(settings, "proposed_nonsense")
    kept = pareto.select(settings, "proposed_trajopt")
    assert [s.label for s in kept] == ["proposed_c2", "proposed_trajopt"]


def test_the_choice_prefers_held_bounds_then_tracking_then_energy(pareto):
    def e(label, energy, iae, held):
        return {"label": label, "energy_ratio": energy, "iae_pos_ratio": iae, "bounds_held": held}

    ref = e("proposed_c2", 1.0, 1.0, 1.0)
    entries = [ref, e("a", 0.5, 1.2, 1.0), e("b", 0.6, 0.9, 1.0), e("c", 0.4, 0.8, 0.5)]
    assert pareto.choose(entries) == "b"  # c leaves the bounds; a tracks worse than the reference
    assert pareto.choose([ref, e("a", 0.5, 1.2, 1.0), e("d", 0.7, 1.1, 0.96)]) == "d"
    assert pareto.choose([ref, e("c", 0.4, 0.8, 0.5)]) is None


SHORT_LINE = {"trajectory": {"accel_time": 1.0, "cruise_time": 2.0, "decel_time": 1.0,
                             "length": 0.6}}  # fmt: skip


@pytest.mark.parametrize("planner", ["c2", "trajopt"])
def test_the_demand_parts_sum_to_the_demand_and_the_plan_part_is_the_plans(pareto, planner):
    import numpy as np

    from uvms_opt.sim import build_method, load

    method = build_method(load("line", SHORT_LINE), planner, "proposed", "pinv", warm=False)
    result = method.run()
    parts = pareto.demand_parts(method, result)
    total = sum(parts[p] for p in pareto.PARTS if p != "plan")
    np.testing.assert_allclose(total, result.f_demand, atol=1e-8)
    assert np.abs(parts["residual"]).max() < 1e-8
    assert np.abs(parts["feedback"]).max() > 1e-3  # the sensors' noise drives the feedback
    plan = method.source.offline_plan()
    if planner == "trajopt":  # the plan's own prediction, from its kernels
        np.testing.assert_allclose(parts["plan"], plan.predicted_effort, atol=1e-9)
    else:  # c2's on the scenario's payload in still water, here at one sample
        from uvms_opt.model.uvms import UVMSModel

        pl = method.scenario.plant
        model = UVMSModel(method.model.params.with_payload(pl.payload_mass,
                                                           pl.payload_net_weight))  # fmt: skip
        k = 100
        tau = model.inverse_dynamics(plan.xi[k], plan.zeta[k], plan.zeta_dot[k])
        np.testing.assert_allclose(parts["plan"][k], model.thrusters.B_pinv @ tau, atol=1e-9)
